//! The byte pipe under every tracker: a serial port opened 8N1 with no flow control, or stdin
//! (mocap-csv only). Reads wait at most ~50 ms so a driver can notice a silent device.

use super::spec::DeviceSpec;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

pub enum Port {
    Serial(Box<dyn serialport::SerialPort>),
    Stdin(std::sync::mpsc::Receiver<Vec<u8>>),
}

impl Port {
    pub fn open(spec: &DeviceSpec) -> Result<Port, String> {
        if spec.path == "-" {
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                let mut stdin = std::io::stdin();
                let mut b = [0u8; 4096];
                while let Ok(n) = stdin.read(&mut b) {
                    if n == 0 || tx.send(b[..n].to_vec()).is_err() {
                        break;
                    }
                }
            });
            return Ok(Port::Stdin(rx));
        }
        serialport::new(&spec.path, spec.baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(50))
            .open()
            .map(Port::Serial)
            .map_err(|e| format!("{}: cannot open: {}", spec.path, open_words(&e)))
    }

    /// Appends what has arrived (waiting up to ~50 ms) to `buf`; Ok(0) when nothing came, Err
    /// when the port is gone.
    pub fn read_some(&mut self, buf: &mut Vec<u8>) -> std::io::Result<usize> {
        match self {
            Port::Serial(p) => {
                let mut tmp = [0u8; 4096];
                match p.read(&mut tmp) {
                    Ok(0) => Err(std::io::Error::new(
                        std::io::ErrorKind::UnexpectedEof,
                        "the port closed",
                    )),
                    Ok(n) => {
                        buf.extend_from_slice(&tmp[..n]);
                        Ok(n)
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(0),
                    Err(e) => Err(e),
                }
            }
            Port::Stdin(rx) => match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(b) => {
                    let n = b.len();
                    buf.extend(b);
                    Ok(n)
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Ok(0),
                Err(_) => Err(std::io::Error::new(
                    std::io::ErrorKind::UnexpectedEof,
                    "stdin closed",
                )),
            },
        }
    }

    /// Writes a command and waits until it is on its way.
    pub fn write_all(&mut self, b: &[u8]) -> std::io::Result<()> {
        match self {
            Port::Serial(p) => {
                p.write_all(b)?;
                p.flush()
            }
            Port::Stdin(_) => Ok(()),
        }
    }

    /// Reads and throws away what arrives until the line has been quiet for `quiet` (or
    /// `longest` has passed): what a device left streaming, or replies nobody wants.
    pub fn drain(&mut self, quiet: Duration, longest: Duration) -> std::io::Result<usize> {
        let start = Instant::now();
        let mut last = Instant::now();
        let mut junk = Vec::new();
        let mut total = 0;
        while last.elapsed() < quiet && start.elapsed() < longest {
            junk.clear();
            let n = self.read_some(&mut junk)?;
            if n > 0 {
                total += n;
                last = Instant::now();
            }
        }
        Ok(total)
    }

    /// Reads until `done` says the reply is complete or `timeout` passes; returns what came.
    pub fn read_reply(
        &mut self,
        timeout: Duration,
        done: impl Fn(&[u8]) -> bool,
    ) -> std::io::Result<Vec<u8>> {
        let deadline = Instant::now() + timeout;
        let mut got = Vec::new();
        while !done(&got) && Instant::now() < deadline {
            self.read_some(&mut got)?;
        }
        Ok(got)
    }

    /// The RTS line, where the port has one (a pty does not).
    pub fn set_rts(&mut self, level: bool) -> bool {
        match self {
            Port::Serial(p) => p.write_request_to_send(level).is_ok(),
            Port::Stdin(_) => false,
        }
    }

    pub fn clear_input(&mut self) {
        if let Port::Serial(p) = self {
            let _ = p.clear(serialport::ClearBuffer::Input);
        }
    }
}

/// A driver's line to its device once start-up is done: the port, its path for messages, and
/// the clock the readings are stamped with (microseconds since streaming began).
pub struct Link {
    pub path: String,
    pub port: Port,
    t0: Instant,
    /// How long a byte takes on the wire at 8N1 (ten bits), microseconds.
    byte_us: f64,
    /// The command that starts the stream, sent with the first `receive` (`starting_with`).
    start: Option<&'static [u8]>,
}

impl Link {
    pub fn new(spec: &DeviceSpec, port: Port) -> Link {
        Link {
            path: spec.path.clone(),
            port,
            t0: Instant::now(),
            byte_us: 10.0 * 1e6 / spec.baud.max(1) as f64,
            start: None,
        }
    }

    /// The link whose stream `command` starts, sent with the first `receive`, not at the end
    /// of start-up: so no stream waits in the port while the host does other things. Bytes
    /// that waited there came at no known time, and stamped by the read that found them, the
    /// take's first frames came up to a period late (a frame "filled in" on every sensor of a
    /// clean Liberty take).
    pub fn starting_with(self, command: &'static [u8]) -> Link {
        Link {
            start: Some(command),
            ..self
        }
    }

    /// When a record's last byte arrived, given the time the read handed it over and how many
    /// bytes came after it in the same read: they were on the wire behind it. (A read can
    /// hold several records; stamping them all with the read's time would bunch frames up.)
    pub fn last_byte_us(&self, read_us: i64, bytes_after: u64) -> i64 {
        read_us - (bytes_after as f64 * self.byte_us).round() as i64
    }

    pub fn now_us(&self) -> i64 {
        self.t0.elapsed().as_micros() as i64
    }

    /// An I/O error as the operator reads it, naming the port.
    pub fn error(&self, e: &std::io::Error) -> String {
        format!("{}: {}", self.path, crate::error::describe_io(e))
    }

    /// Appends what has arrived (waiting up to ~50 ms) to `raw`; returns where the new bytes
    /// start and the time they were handed over. Err when the device is gone.
    pub fn receive(&mut self, raw: &mut Vec<u8>) -> Result<(usize, i64), String> {
        if let Some(c) = self.start.take() {
            self.port.write_all(c).map_err(|e| self.error(&e))?;
        }
        let start = raw.len();
        self.port.read_some(raw).map_err(|e| self.error(&e))?;
        Ok((start, self.now_us()))
    }
}

/// Why a port did not open, in an operator's words: the C library's "Not a typewriter"
/// (ENOTTY: the path is a file or device that is not a serial line) says nothing to most.
fn open_words(e: &serialport::Error) -> String {
    match e.kind() {
        serialport::ErrorKind::Io(kind) => crate::error::describe_io(&std::io::Error::from(kind)),
        _ if e.description.contains("Not a typewriter") => {
            "it is not a serial port (is this the tracker's port? ls /dev/serial/by-id)".into()
        }
        _ => e.description.clone(),
    }
}
