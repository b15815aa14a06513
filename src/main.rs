use clap::Parser;

/// Counts the bytes live, so `septet bench readers` can say what an input made a reader hold.
#[global_allocator]
static ALLOC: septet::bench::alloc::Counting = septet::bench::alloc::Counting;

fn main() {
    let cli = septet::cli::Cli::parse();
    if let Err(e) = septet::cli::run(cli) {
        // A reader that stopped reading ends the job quietly, as for any tool.
        if !e.is_closed_output() {
            septet::say!("septet: {e}");
        }
        std::process::exit(e.exit_code());
    }
}
