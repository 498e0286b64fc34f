//! `wire`: the protocol's messages over the network (remote agents, over Zenoh). A message
//! is the same `#[repr(C)]` bytes a local sample holds, behind an [`Envelope`] that names
//! the run (its nonce), the block, the kind of message and the agent it comes from or is
//! meant for: `Envelope | header | slice`. A received message is checked as strictly as a
//! local sample is typed: its size against the header's count, the envelope's magic,
//! protocol version, nonce, block and kind, and every value is copied out into an aligned
//! value before it is read (a network buffer has no alignment).

use swarmlab_protocol::command::{CommandHeader, ModelReport, RobotCommand};
use swarmlab_protocol::frame::{FrameHeader, PuckSighting, RobotFrame, RobotSighting};
use swarmlab_protocol::info::{RunInfo, PROTOCOL_VERSION};
use swarmlab_protocol::state::{ControllerState, QueueState, ResumeHeader};

/// The first four bytes of every network message.
pub const WIRE_MAGIC: u32 = u32::from_le_bytes(*b"SWZ1");

/// What a network message carries ([`Envelope::kind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Kind {
    /// Agent to world: a [`CommandHeader`] and the block's commands (or a hello).
    Commands = 1,
    /// World to agent: a [`FrameHeader`] and the block's frames.
    Frames = 2,
    /// World to agent: a [`ResumeHeader`] and the block's controller states.
    Resume = 3,
    /// World to agent: the [`RunInfo`] (the answer to an agent's query).
    Info = 4,
}

/// The head of every network message.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C)]
pub struct Envelope {
    /// [`WIRE_MAGIC`].
    pub magic: u32,
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol: u32,
    /// The run's nonce ([`RunInfo::nonce`]); 0 in the world's info answer is never valid.
    pub nonce: u64,
    /// The agent block.
    pub block: u32,
    /// A [`Kind`].
    pub kind: u32,
    /// The agent's own id (random per process): the sender of commands, the addressee of
    /// a resume; 0 in frames and info (for whoever drives the block).
    pub peer: u64,
}

/// Types whose every bit pattern is a valid value and that have no padding bytes: they
/// can be sent as their bytes and rebuilt from any bytes of their size.
///
/// # Safety
/// Implement only for `#[repr(C)]` types made of integers, floats and arrays or other
/// `Plain` types, with explicit padding fields (no implicit padding).
pub unsafe trait Plain: Copy + Default {}

// SAFETY: each is `#[repr(C)]` of integers, floats and arrays with explicit padding fields;
// `layout_has_no_padding` below checks their sizes against the sum of their fields.
unsafe impl Plain for Envelope {}
unsafe impl Plain for FrameHeader {}
unsafe impl Plain for RobotFrame {}
unsafe impl Plain for CommandHeader {}
unsafe impl Plain for RobotCommand {}
unsafe impl Plain for ResumeHeader {}
unsafe impl Plain for ControllerState {}
unsafe impl Plain for RunInfo {}
// SAFETY: a byte has no padding and every value is valid.
unsafe impl Plain for u8 {}

/// The bytes of a slice of plain values.
pub fn bytes_of<T: Plain>(v: &[T]) -> &[u8] {
    // SAFETY: `Plain` types have no padding, so every byte is initialised.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) }
}

/// Copies `bytes` (exactly `out.len()` values' worth) into the aligned values `out`.
pub fn copy_plain<T: Plain>(bytes: &[u8], out: &mut [T]) {
    assert_eq!(
        bytes.len(),
        std::mem::size_of_val(out),
        "copy_plain: sizes differ"
    );
    copy_into(bytes, out);
}

fn copy_into<T: Plain>(bytes: &[u8], out: &mut [T]) {
    debug_assert_eq!(bytes.len(), std::mem::size_of_val(out));
    // SAFETY: `out` has room for `bytes.len()` bytes, the regions are distinct, and any
    // bytes make valid `Plain` values.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), out.as_mut_ptr().cast::<u8>(), bytes.len())
    }
}

fn read<T: Plain>(bytes: &[u8]) -> T {
    let mut v = [T::default()];
    copy_into(&bytes[..std::mem::size_of::<T>()], &mut v);
    v[0]
}

/// Why a network message was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    /// Shorter than its envelope and header.
    #[error("{got} bytes, shorter than an envelope and a header ({need} bytes)")]
    Short {
        /// Bytes received.
        got: usize,
        /// Bytes needed.
        need: usize,
    },
    /// Not a swarmlab message.
    #[error("no swarmlab magic (got {0:#010x})")]
    Magic(u32),
    /// Another protocol version.
    #[error("protocol {got}, this side speaks {ours}")]
    Protocol {
        /// The sender's version.
        got: u32,
        /// Ours.
        ours: u32,
    },
    /// Another kind of message than this key carries.
    #[error("message kind {got}, expected {expected}")]
    Kind {
        /// Received.
        got: u32,
        /// Expected.
        expected: u32,
    },
    /// Another run (an agent or world of an earlier run under the same prefix).
    #[error("run nonce {got:#x}, this run's is {ours:#x} (another run)")]
    Nonce {
        /// Received.
        got: u64,
        /// Ours.
        ours: u64,
    },
    /// Another block than the key's.
    #[error("block {got}, expected block {expected}")]
    Block {
        /// Received.
        got: u32,
        /// Expected.
        expected: u32,
    },
    /// The slice's size does not match the header's count.
    #[error("{bytes} bytes of payload for {count} values of {size} bytes")]
    Size {
        /// Payload bytes after the header.
        bytes: usize,
        /// The header's count.
        count: usize,
        /// Bytes per value.
        size: usize,
    },
}

/// What a receiver expects of a message's envelope.
#[derive(Debug, Clone, Copy)]
pub struct Expect {
    /// The kind.
    pub kind: Kind,
    /// The run's nonce, when known (an agent asking for the info knows none yet).
    pub nonce: Option<u64>,
    /// The block.
    pub block: u32,
}

/// Appends a message (`Envelope | header | values`) to `out`, which is cleared first.
pub fn encode<H: Plain, T: Plain>(
    out: &mut Vec<u8>,
    envelope: &Envelope,
    header: &H,
    values: &[T],
) {
    out.clear();
    out.extend_from_slice(bytes_of(std::slice::from_ref(envelope)));
    out.extend_from_slice(bytes_of(std::slice::from_ref(header)));
    out.extend_from_slice(bytes_of(values));
}

/// The envelope to send a message of `kind` with.
pub fn envelope(kind: Kind, nonce: u64, block: u32, peer: u64) -> Envelope {
    Envelope {
        magic: WIRE_MAGIC,
        protocol: PROTOCOL_VERSION,
        nonce,
        block,
        kind: kind as u32,
        peer,
    }
}

/// Checks a message and copies its envelope and header out; the values' bytes follow.
pub fn decode_head<'a, H: Plain>(
    bytes: &'a [u8],
    expect: &Expect,
) -> Result<(Envelope, H, &'a [u8]), WireError> {
    let e = std::mem::size_of::<Envelope>();
    let need = e + std::mem::size_of::<H>();
    if bytes.len() < need {
        return Err(WireError::Short {
            got: bytes.len(),
            need,
        });
    }
    let env: Envelope = read(bytes);
    if env.magic != WIRE_MAGIC {
        return Err(WireError::Magic(env.magic));
    }
    if env.protocol != PROTOCOL_VERSION {
        return Err(WireError::Protocol {
            got: env.protocol,
            ours: PROTOCOL_VERSION,
        });
    }
    if env.kind != expect.kind as u32 {
        return Err(WireError::Kind {
            got: env.kind,
            expected: expect.kind as u32,
        });
    }
    if let Some(ours) = expect.nonce {
        if env.nonce != ours {
            return Err(WireError::Nonce {
                got: env.nonce,
                ours,
            });
        }
    }
    if env.block != expect.block {
        return Err(WireError::Block {
            got: env.block,
            expected: expect.block,
        });
    }
    let header: H = read(&bytes[e..]);
    Ok((env, header, &bytes[need..]))
}

/// Copies exactly `count` values out of `rest` into `out` (resized, its capacity reused).
pub fn decode_values<T: Plain>(
    rest: &[u8],
    count: usize,
    out: &mut Vec<T>,
) -> Result<(), WireError> {
    let size = std::mem::size_of::<T>();
    if rest.len() != count.saturating_mul(size) {
        return Err(WireError::Size {
            bytes: rest.len(),
            count,
            size,
        });
    }
    out.clear();
    out.resize(count, T::default());
    copy_into(rest, out);
    Ok(())
}

/// Sizes of the types a message carries, against the sum of their fields' sizes: a
/// mismatch would mean implicit padding, which `Plain` forbids.
#[doc(hidden)]
pub fn layout_has_no_padding() -> bool {
    use std::mem::size_of as s;
    let puck = s::<u32>() + 2 * s::<f32>() + 4;
    let frame = 8
        + 8
        + 4
        + 4
        + 4 * swarmlab_protocol::consts::IR_SENSORS
        + puck * swarmlab_protocol::consts::CAMERA_MAX_PUCKS
        + puck * swarmlab_protocol::consts::CAMERA_MAX_ROBOTS;
    let queue = s::<QueueState>();
    let state =
        16 + 16 + 8 + 32 + 4 + 4 + 2 * queue + 2 * swarmlab_protocol::state::RESUME_QUEUE_MAX + 8;
    let report = s::<ModelReport>();
    s::<PuckSighting>() == puck
        && s::<RobotSighting>() == puck
        && s::<RobotFrame>() == frame
        && queue == 16
        && report == 28
        && s::<ControllerState>() == state
        && s::<RobotCommand>() == 8 + 4 + 4 + 4 + 4 + 4 + report + state
        && s::<Envelope>() == 32
        && s::<FrameHeader>() == 16
        && s::<CommandHeader>() == 16
        && s::<ResumeHeader>() == 16
        && s::<RunInfo>() == 4 * 4 + 8 + 8 + 1 + 5 + 2 + 32 + 8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_padding_in_what_crosses_the_network() {
        assert!(layout_has_no_padding());
    }

    #[test]
    fn a_message_round_trips_and_every_check_refuses() {
        let cmds: Vec<RobotCommand> = (0..3).map(|i| RobotCommand::null(7, i, 1)).collect();
        let mut buf = Vec::new();
        let head = CommandHeader {
            tick: 7,
            agent: 2,
            flags: 0,
        };
        encode(&mut buf, &envelope(Kind::Commands, 42, 2, 9), &head, &cmds);
        let expect = Expect {
            kind: Kind::Commands,
            nonce: Some(42),
            block: 2,
        };
        // Misaligned on purpose: one byte in.
        let mut shifted = vec![0u8];
        shifted.extend_from_slice(&buf);
        let (env, h, rest) = decode_head::<CommandHeader>(&shifted[1..], &expect).unwrap();
        assert_eq!((env.peer, h), (9, head));
        let mut out: Vec<RobotCommand> = Vec::new();
        decode_values(rest, 3, &mut out).unwrap();
        assert_eq!(out, cmds);
        assert!(matches!(
            decode_values(rest, 2, &mut out),
            Err(WireError::Size { .. })
        ));
        assert!(matches!(
            decode_values(&rest[1..], 3, &mut out),
            Err(WireError::Size { .. })
        ));
        let bad = |e: Expect| decode_head::<CommandHeader>(&buf, &e).unwrap_err();
        assert!(matches!(
            bad(Expect {
                nonce: Some(1),
                ..expect
            }),
            WireError::Nonce { .. }
        ));
        assert!(matches!(
            bad(Expect { block: 1, ..expect }),
            WireError::Block { .. }
        ));
        assert!(matches!(
            bad(Expect {
                kind: Kind::Frames,
                ..expect
            }),
            WireError::Kind { .. }
        ));
        assert!(matches!(
            decode_head::<CommandHeader>(&buf[..40], &expect),
            Err(WireError::Short { .. })
        ));
        let mut wrong = buf.clone();
        wrong[4] ^= 1;
        assert!(matches!(
            decode_head::<CommandHeader>(&wrong, &expect),
            Err(WireError::Protocol { .. })
        ));
        wrong[0] ^= 1;
        assert!(matches!(
            decode_head::<CommandHeader>(&wrong, &expect),
            Err(WireError::Magic(_))
        ));
    }
}
