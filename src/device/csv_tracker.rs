//! The host side of the mocap-csv line protocol: nothing to configure, lines in, samples out.

use super::port::{Link, Port};
use super::spec::DeviceSpec;
use super::{Reading, Tracker, csvline};

pub struct CsvTracker {
    link: Link,
    decoder: csvline::Decoder,
}

impl CsvTracker {
    pub fn open(spec: &DeviceSpec) -> Result<CsvTracker, String> {
        Ok(CsvTracker {
            link: Link::new(spec, Port::open(spec)?),
            decoder: csvline::Decoder::default(),
        })
    }
}

impl Tracker for CsvTracker {
    fn read(&mut self, raw: &mut Vec<u8>, out: &mut Vec<Reading>) -> Result<usize, String> {
        let (start, now) = self.link.receive(raw)?;
        let mut lines = Vec::new();
        self.decoder.push(&raw[start..], &mut lines);
        let before = out.len();
        out.extend(lines.into_iter().map(|l| Reading {
            host_us: now,
            sensor: l.sample.sensor,
            pos: l.sample.pos,
            rot: l.sample.rot,
            clipped: false,
        }));
        Ok(out.len() - before)
    }

    fn now_us(&self) -> i64 {
        self.link.now_us()
    }

    fn notes(&self) -> &[String] {
        &[]
    }

    fn discarded(&self) -> usize {
        self.decoder.bad_lines
    }

    fn clipped(&self) -> usize {
        0
    }
}
