//! A short run of `septet bench readers` (the README gives the long one): every file reader
//! fed mutated real files, with the allocator counting, must never panic and never hold more
//! than a small multiple of the input's size.

#[global_allocator]
static ALLOC: septet::bench::alloc::Counting = septet::bench::alloc::Counting;

#[test]
fn no_mutated_file_makes_a_reader_panic_or_balloon() {
    let dir = tempfile::tempdir().unwrap();
    let mocap = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/mocap");
    let found = septet::bench::readers::fuzz_all(300, dir.path(), &mocap).unwrap();
    assert_eq!(found.len(), 8, "every reader ran");
    for (name, f) in &found {
        eprintln!(
            "{name}: {} inputs, {} read, worst {} B for {} B",
            f.inputs, f.accepted, f.worst_memory.0, f.worst_memory.1
        );
        assert_eq!(f.inputs, 300, "{name}");
        assert!(f.seed_read, "{name}: the unmutated seed reads");
        assert!(f.worst_memory.0 > 0, "{name}: the allocator counted");
        assert!(f.panics.is_empty(), "{name}: {:?}", f.panics);
        assert!(
            f.over_allowance.is_empty(),
            "{name}: {:?}",
            f.over_allowance
        );
    }
}

#[test]
fn a_header_that_claims_a_billion_frames_reserves_nothing_from_it() {
    let dir = tempfile::tempdir().unwrap();
    let bvh = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/mocap/cmu_mb/02_01.bvh"),
    )
    .unwrap();
    let lying = bvh.replace("Frames: 343", "Frames: 1000000000");
    let p = dir.path().join("lying.bvh");
    std::fs::write(&p, &lying).unwrap();
    septet::bench::alloc::reset_peak();
    let base = septet::bench::alloc::live();
    let clip = septet::clip::import::import_bvh(&p, &Default::default()).unwrap();
    let held = (septet::bench::alloc::peak() - base) as usize;
    assert_eq!(clip.frames.len(), 343);
    assert!(
        held < septet::bench::readers::memory_allowance(lying.len()),
        "{held} bytes for a {} byte file",
        lying.len()
    );
}
