//! MAVLink frames out of received bytes, counting what is dropped. The crate's readers skip
//! a bad frame silently; onboard, a flood of them is a finding, so this scans a datagram
//! itself and asks the crate only for the CRC seed and the payload's parse.

use mavlink::ardupilotmega::MavMessage;
use mavlink::{MavHeader, MavlinkVersion, Message};

/// What was made of the bytes received so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Frames parsed into messages.
    pub frames: u64,
    /// Frames of each version (v1, v2).
    pub v1: u64,
    /// MAVLink 2 frames.
    pub v2: u64,
    /// Frames whose checksum did not match (for their message id).
    pub bad_crc: u64,
    /// Frames cut short by the end of a datagram.
    pub truncated: u64,
    /// Frames of a message id neither dialect knows.
    pub unknown_id: u64,
    /// Frames whose payload did not parse (an enum or flag value out of range).
    pub bad_payload: u64,
    /// Bytes outside any frame.
    pub noise_bytes: u64,
    /// Messages dropped because the slice loop was behind (the queue was full).
    pub overflow: u64,
}

impl Counts {
    /// Frames dropped for any reason.
    pub fn dropped(&self) -> u64 {
        self.bad_crc + self.truncated + self.unknown_id + self.bad_payload + self.overflow
    }
}

const V1_HEADER: usize = 6;
const V2_HEADER: usize = 10;
const SIGNATURE: usize = 13;

/// Every message in `bytes` (a datagram, or what a stream has delivered), counted into
/// `counts`. Returns where a frame cut short by the end of `bytes` starts: a datagram
/// counts it as truncated, a stream keeps it for the next read.
pub fn frames(bytes: &[u8], counts: &mut Counts, mut each: impl FnMut(MavHeader, MavMessage)) -> Option<usize> {
    let mut at = 0;
    while at < bytes.len() {
        let version = match bytes[at] {
            mavlink::MAV_STX => MavlinkVersion::V1,
            mavlink::MAV_STX_V2 => MavlinkVersion::V2,
            _ => {
                counts.noise_bytes += 1;
                at += 1;
                continue;
            }
        };
        let rest = &bytes[at..];
        let header = if version == MavlinkVersion::V1 { V1_HEADER } else { V2_HEADER };
        if rest.len() < header {
            return Some(at);
        }
        let len = rest[1] as usize;
        let signed = version == MavlinkVersion::V2 && rest[2] & 1 != 0;
        let total = header + len + 2 + if signed { SIGNATURE } else { 0 };
        if rest.len() < total {
            return Some(at);
        }
        let (id, seq, sys, comp) = match version {
            MavlinkVersion::V1 => (u32::from(rest[5]), rest[2], rest[3], rest[4]),
            MavlinkVersion::V2 => (u32::from_le_bytes([rest[7], rest[8], rest[9], 0]), rest[4], rest[5], rest[6]),
        };
        if MavMessage::default_message_from_id(id).is_none() {
            // Without the id's CRC seed the frame cannot be checked; skip it whole.
            counts.unknown_id += 1;
            at += total;
            continue;
        }
        let crc = mavlink::calculate_crc(&rest[1..header + len], MavMessage::extra_crc(id));
        if crc != u16::from_le_bytes([rest[header + len], rest[header + len + 1]]) {
            // A false start (an STX byte inside other data) looks the same: rescan after it.
            counts.bad_crc += 1;
            at += 1;
            continue;
        }
        match MavMessage::parse(version, id, &rest[header..header + len]) {
            Ok(msg) => {
                counts.frames += 1;
                *(if version == MavlinkVersion::V1 { &mut counts.v1 } else { &mut counts.v2 }) += 1;
                each(MavHeader { system_id: sys, component_id: comp, sequence: seq }, msg);
            }
            Err(_) => counts.bad_payload += 1,
        }
        at += total;
    }
    None
}

/// As `frames`, for one datagram: a frame it cuts short is counted as truncated.
pub fn datagram(bytes: &[u8], counts: &mut Counts, each: impl FnMut(MavHeader, MavMessage)) {
    if frames(bytes, counts, each).is_some() {
        counts.truncated += 1;
    }
}

/// `msg` framed as MAVLink `version`, ready for the wire.
pub fn encode(version: MavlinkVersion, header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut out = Vec::with_capacity(mavlink::MAX_FRAME_SIZE);
    // Writing into a Vec cannot fail.
    let _ = mavlink::write_versioned_msg(&mut out, version, header, msg);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::ardupilotmega::{HEARTBEAT_DATA, MavMessage};

    fn heartbeat(version: MavlinkVersion) -> Vec<u8> {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: 7 };
        encode(version, h, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()))
    }

    #[test]
    fn good_frames_of_both_versions_parse_and_bad_ones_are_counted() {
        let mut bytes = heartbeat(MavlinkVersion::V1);
        bytes.extend(heartbeat(MavlinkVersion::V2));
        let mut bad = heartbeat(MavlinkVersion::V2);
        let n = bad.len();
        bad[n - 1] ^= 0xff;
        bytes.extend(&bad);
        bytes.extend([0u8, 1, 2]);
        bytes.extend(&heartbeat(MavlinkVersion::V2)[..5]);
        let (mut counts, mut seen) = (Counts::default(), 0);
        datagram(&bytes, &mut counts, |h, m| {
            assert_eq!((h.system_id, h.sequence), (1, 7));
            assert!(matches!(m, MavMessage::HEARTBEAT(_)));
            seen += 1;
        });
        assert_eq!(seen, 2);
        assert_eq!((counts.v1, counts.v2, counts.bad_crc, counts.truncated), (1, 1, 1, 1));
        assert!(counts.noise_bytes >= 3, "{counts:?}");
    }

    #[test]
    fn an_unknown_message_id_is_counted_and_skipped() {
        let mut f = heartbeat(MavlinkVersion::V2);
        // Message id 0x7fffff: no dialect has it.
        f[7..10].copy_from_slice(&[0xff, 0xff, 0x7f]);
        f.extend(heartbeat(MavlinkVersion::V2));
        let (mut counts, mut seen) = (Counts::default(), 0);
        datagram(&f, &mut counts, |_, _| seen += 1);
        assert_eq!((seen, counts.unknown_id), (1, 1));
    }
}

#[cfg(test)]
mod truncation {
    use super::*;
    use mavlink::ardupilotmega::{MavSysStatusSensor, SYS_STATUS_DATA};

    #[test]
    fn a_mavlink2_payload_with_trailing_zeros_parses_whole() {
        let gyro = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO;
        let msg = MavMessage::SYS_STATUS(SYS_STATUS_DATA {
            onboard_control_sensors_present: gyro,
            onboard_control_sensors_enabled: gyro,
            onboard_control_sensors_health: MavSysStatusSensor::empty(),
            ..Default::default()
        });
        let bytes = encode(MavlinkVersion::V2, MavHeader::default(), &msg);
        let mut counts = Counts::default();
        let mut got = None;
        datagram(&bytes, &mut counts, |_, m| got = Some(m));
        assert_eq!(got, Some(msg), "{counts:?} {bytes:?}");
    }
}
