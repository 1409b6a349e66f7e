//! The wire format between `supertwist control` and a plant (`supertwist serve-plant`, or a
//! rig bridge that speaks it): UDP datagrams, little-endian, each ending in a CRC-32 of what
//! precedes it. docs/protocol.md is this module for a rig engineer.

/// The protocol's version; a peer of another version is refused by name.
pub const VERSION: u16 = 1;

/// A request's first bytes.
pub const REQUEST_MAGIC: [u8; 4] = *b"STWQ";
/// An answer's first bytes.
pub const ANSWER_MAGIC: [u8; 4] = *b"STWA";

/// Bytes of a request.
pub const REQUEST_LEN: usize = 44;
/// Bytes of an answer.
pub const ANSWER_LEN: usize = 100;

/// What a request asks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RequestKind {
    /// Start (or restart) a session: the plant at `t = 0`, answered with sample 0.
    Hello = 1,
    /// Apply the torque of sample `seq` over `[t_seq, t_seq+1)`: answered with sample
    /// `seq + 1`.
    Step = 2,
}

/// A request from the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Request {
    /// Hello or step.
    pub kind: RequestKind,
    /// The joint (1-based) the controller drives.
    pub joint: u16,
    /// The controller's session: chosen at random per run, the same in every request of it.
    pub session: u32,
    /// The sample `k` whose torque this is (0 for a hello).
    pub seq: u64,
    /// `t_k` (s).
    pub t: f64,
    /// The torque applied over `[t_k, t_k+1)` (N·m).
    pub torque: f64,
}

/// How the plant answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnswerStatus {
    /// The measurement of sample `seq`.
    Ok = 0,
    /// The plant diverged at `t`: no further steps.
    Diverged = 1,
    /// The scenario's duration ends at `t`: no further steps.
    Finished = 2,
    /// Another session holds this joint.
    Busy = 3,
    /// The plant knows no session on this joint (it was restarted): say hello again.
    Unknown = 4,
    /// The plant has no joint of the request's number.
    NoJoint = 5,
    /// The request is of another protocol version (this answer's header says the plant's).
    OtherVersion = 6,
    /// A field of the request is out of its range: `t` is not the time of the sample `seq`
    /// names, the reserved field is not 0, or the torque is not finite.
    Malformed = 7,
}

/// An answer from the plant: what the sensor reads at sample `seq`, and (from a simulated
/// plant) the true state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Answer {
    /// Ok, or why not.
    pub status: AnswerStatus,
    /// The joint (1-based).
    pub joint: u16,
    /// The session it answers.
    pub session: u32,
    /// The sample `k` of the measurement.
    pub seq: u64,
    /// `t_k` (s).
    pub t: f64,
    /// Measured motor angle, its rate (measured or estimated) and the link angle: rad, rad/s.
    pub measured: [f64; 3],
    /// True `[theta, theta_dot, phi, phi_dot]` (rad, rad/s); a rig sends its best measurement.
    pub state: [f64; 4],
    /// The disturbance torque acting at `t_k` (N·m); 0 where unknown.
    pub disturbance: f64,
}

/// Why a datagram was not taken.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Refused {
    /// Not this protocol (wrong length or first bytes).
    Foreign,
    /// This protocol, another version.
    Version(u16),
    /// The checksum does not match.
    Corrupt,
    /// A request of this protocol, whole, with a field out of its range: the joint and
    /// session it came from, to answer [`AnswerStatus::Malformed`] to.
    Malformed {
        /// The request's joint.
        joint: u16,
        /// The request's session.
        session: u32,
    },
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refused::Foreign => f.write_str("not a supertwist datagram"),
            Refused::Version(v) => write!(
                f,
                "protocol version {v}, this program speaks version {VERSION}"
            ),
            Refused::Corrupt => f.write_str("checksum mismatch"),
            Refused::Malformed { .. } => f.write_str("a field out of its range"),
        }
    }
}

struct Writer<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) {
        self.buf[self.at..self.at + bytes.len()].copy_from_slice(bytes);
        self.at += bytes.len();
    }
    fn seal(self) {
        let crc = crc32fast::hash(&self.buf[..self.at]);
        self.buf[self.at..self.at + 4].copy_from_slice(&crc.to_le_bytes());
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let out = self.buf[self.at..self.at + N]
            .try_into()
            .expect("length checked");
        self.at += N;
        out
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
}

/// Checks a datagram's length, first bytes, version and checksum.
fn open(buf: &[u8], magic: [u8; 4], len: usize) -> Result<Reader<'_>, Refused> {
    if buf.len() < 6 || buf[..4] != magic {
        return Err(Refused::Foreign);
    }
    let version = u16::from_le_bytes([buf[4], buf[5]]);
    if version != VERSION {
        return Err(Refused::Version(version));
    }
    if buf.len() != len {
        return Err(Refused::Foreign);
    }
    let crc = u32::from_le_bytes(buf[len - 4..].try_into().expect("four bytes"));
    if crc32fast::hash(&buf[..len - 4]) != crc {
        return Err(Refused::Corrupt);
    }
    Ok(Reader { buf, at: 6 })
}

impl Request {
    /// The datagram.
    pub fn encode(&self) -> [u8; REQUEST_LEN] {
        let mut buf = [0u8; REQUEST_LEN];
        let mut w = Writer {
            buf: &mut buf,
            at: 0,
        };
        w.put(&REQUEST_MAGIC);
        w.put(&VERSION.to_le_bytes());
        w.put(&(self.kind as u16).to_le_bytes());
        w.put(&self.joint.to_le_bytes());
        w.put(&0u16.to_le_bytes());
        w.put(&self.session.to_le_bytes());
        w.put(&self.seq.to_le_bytes());
        w.put(&self.t.to_le_bytes());
        w.put(&self.torque.to_le_bytes());
        w.seal();
        buf
    }

    /// The request in a datagram.
    pub fn decode(buf: &[u8]) -> Result<Request, Refused> {
        let mut r = open(buf, REQUEST_MAGIC, REQUEST_LEN)?;
        let kind = match r.u16() {
            1 => RequestKind::Hello,
            2 => RequestKind::Step,
            _ => return Err(Refused::Foreign),
        };
        let joint = r.u16();
        let reserved = r.u16();
        let q = Request {
            kind,
            joint,
            session: r.u32(),
            seq: r.u64(),
            t: r.f64(),
            torque: r.f64(),
        };
        if reserved != 0 {
            return Err(Refused::Malformed {
                joint,
                session: q.session,
            });
        }
        Ok(q)
    }
}

impl Answer {
    /// The datagram.
    pub fn encode(&self) -> [u8; ANSWER_LEN] {
        let mut buf = [0u8; ANSWER_LEN];
        let mut w = Writer {
            buf: &mut buf,
            at: 0,
        };
        w.put(&ANSWER_MAGIC);
        w.put(&VERSION.to_le_bytes());
        w.put(&1u16.to_le_bytes());
        w.put(&self.joint.to_le_bytes());
        w.put(&(self.status as u16).to_le_bytes());
        w.put(&self.session.to_le_bytes());
        w.put(&self.seq.to_le_bytes());
        w.put(&self.t.to_le_bytes());
        for v in self.measured.iter().chain(&self.state) {
            w.put(&v.to_le_bytes());
        }
        w.put(&self.disturbance.to_le_bytes());
        w.seal();
        buf
    }

    /// The answer in a datagram.
    pub fn decode(buf: &[u8]) -> Result<Answer, Refused> {
        let mut r = open(buf, ANSWER_MAGIC, ANSWER_LEN)?;
        if r.u16() != 1 {
            return Err(Refused::Foreign);
        }
        let joint = r.u16();
        let status = match r.u16() {
            0 => AnswerStatus::Ok,
            1 => AnswerStatus::Diverged,
            2 => AnswerStatus::Finished,
            3 => AnswerStatus::Busy,
            4 => AnswerStatus::Unknown,
            5 => AnswerStatus::NoJoint,
            6 => AnswerStatus::OtherVersion,
            7 => AnswerStatus::Malformed,
            _ => return Err(Refused::Foreign),
        };
        let session = r.u32();
        let seq = r.u64();
        let t = r.f64();
        let measured = [r.f64(), r.f64(), r.f64()];
        let state = [r.f64(), r.f64(), r.f64(), r.f64()];
        Ok(Answer {
            status,
            joint,
            session,
            seq,
            t,
            measured,
            state,
            disturbance: r.f64(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datagrams_round_trip_and_damage_is_refused_by_kind() {
        let q = Request {
            kind: RequestKind::Step,
            joint: 2,
            session: 0xdead_beef,
            seq: 12_345,
            t: 12.345,
            torque: -1.5e-3,
        };
        let bytes = q.encode();
        assert_eq!(Request::decode(&bytes), Ok(q));
        let a = Answer {
            status: AnswerStatus::Finished,
            joint: 1,
            session: 7,
            seq: 19_999,
            t: 19.999,
            measured: [0.1, -0.2, 0.3],
            state: [1.0, 2.0, 3.0, f64::MIN_POSITIVE],
            disturbance: -0.25,
        };
        let bytes_a = a.encode();
        assert_eq!(Answer::decode(&bytes_a), Ok(a));
        // One bit flipped anywhere before the checksum.
        for i in 6..REQUEST_LEN - 4 {
            let mut b = bytes;
            b[i] ^= 0x10;
            assert_eq!(Request::decode(&b), Err(Refused::Corrupt), "byte {i}");
        }
        let mut v2 = bytes;
        v2[4] = 2;
        assert_eq!(Request::decode(&v2), Err(Refused::Version(2)));
        // The reserved field set (checksum made good): malformed, naming whom to answer.
        let mut reserved = bytes;
        reserved[10] = 1;
        let crc = crc32fast::hash(&reserved[..REQUEST_LEN - 4]);
        reserved[REQUEST_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            Request::decode(&reserved),
            Err(Refused::Malformed {
                joint: 2,
                session: 0xdead_beef
            })
        );
        for status in [
            AnswerStatus::NoJoint,
            AnswerStatus::OtherVersion,
            AnswerStatus::Malformed,
        ] {
            let a = Answer { status, ..a };
            assert_eq!(Answer::decode(&a.encode()), Ok(a));
        }
        assert_eq!(
            Request::decode(b"GET / HTTP/1.1\r\n"),
            Err(Refused::Foreign)
        );
        assert_eq!(
            Request::decode(&bytes_a),
            Err(Refused::Foreign),
            "an answer is no request"
        );
        assert_eq!(Request::decode(&bytes[..40]), Err(Refused::Foreign));
        // The layout docs/protocol.md gives: the torque at bytes 32..40.
        assert_eq!(
            f64::from_le_bytes(bytes[32..40].try_into().unwrap()),
            -1.5e-3
        );
        assert_eq!(
            u64::from_le_bytes(bytes[16..24].try_into().unwrap()),
            12_345
        );
    }
}
