//! mocap-csv v1 as a line protocol over a serial line or pipe: bytes in, samples out.

use crate::formats::mocap_csv::{Line, Units, parse_line};

#[derive(Clone, Debug)]
pub struct Decoder {
    units: Units,
    buf: Vec<u8>,
    pub bad_lines: usize,
    pub last_error: Option<String>,
}

impl Default for Decoder {
    fn default() -> Self {
        Decoder {
            units: Units::Metres,
            buf: Vec::new(),
            bad_lines: 0,
            last_error: None,
        }
    }
}

impl Decoder {
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<Line>) {
        self.buf.extend_from_slice(bytes);
        while let Some(nl) = self.buf.iter().position(|&b| b == b'\n') {
            let raw: Vec<u8> = self.buf.drain(..=nl).collect();
            let text = String::from_utf8_lossy(&raw);
            let line = text.trim_end_matches(['\r', '\n']);
            if line.trim().is_empty() || line.trim_start().starts_with("t_us") {
                continue;
            }
            if let Some(comment) = line.strip_prefix('#') {
                for w in comment.split_whitespace() {
                    if let Some(u) = w.strip_prefix("units=").and_then(Units::parse) {
                        self.units = u;
                    }
                }
                continue;
            }
            match parse_line(line, self.units.scale()) {
                Ok(l) => out.push(l),
                Err(e) => {
                    self.bad_lines += 1;
                    self.last_error = Some(e);
                }
            }
        }
        if self.buf.len() > 64 * 1024 {
            self.bad_lines += 1;
            self.buf.clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::mocap_csv::checksum;

    #[test]
    fn lines_with_checksums_and_units_split_anywhere() {
        let body = "1000,3,10,20,30,1,0,0,0";
        let text = format!(
            "# mocap-csv v1 units=cm\n{body}{}\r\n1000,4,1,2,3,1,0,0,0*00\nbroken\n",
            checksum(body)
        );
        let mut d = Decoder::default();
        let mut out = vec![];
        for b in text.as_bytes().chunks(3) {
            d.push(b, &mut out);
        }
        assert_eq!(out.len(), 1);
        assert!((out[0].sample.pos.z - 0.3).abs() < 1e-12);
        assert_eq!(d.bad_lines, 2);
    }
}
