//! Hostile MAVLink at `sortie onboard`: a peer floods its port with bad CRCs, truncated
//! frames, unknown message ids, noise, and valid MAVLink 1 and 2 frames mixed in, as fast as
//! it can (about 10^5 datagrams a second). Everything bad is counted and dropped, the valid
//! telemetry still becomes evidence, every slice is on time and memory stays bounded.

mod common;

use mavlink::ardupilotmega::{HEARTBEAT_DATA, MavAutopilot, MavMessage, MavSysStatusSensor, MavType, SYS_STATUS_DATA};
use mavlink::{MavHeader, MavlinkVersion};
use sortie::onboard::frame::encode;
use std::net::UdpSocket;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sortie-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The datagrams of one round: two valid frames and five hostile ones.
fn round(k: u64) -> Vec<Vec<u8>> {
    let h = MavHeader { system_id: 1, component_id: 1, sequence: k as u8 };
    let healthy = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO;
    let status = MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: healthy,
        onboard_control_sensors_enabled: healthy,
        onboard_control_sensors_health: healthy,
        ..Default::default()
    });
    let beat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        ..Default::default()
    });
    let v2 = encode(MavlinkVersion::V2, h, &status);
    let v1 = encode(MavlinkVersion::V1, h, &beat);
    let mut bad_crc = v2.clone();
    let n = bad_crc.len();
    bad_crc[n - 2] ^= 0x5a;
    let truncated = v2[..v2.len() / 2].to_vec();
    let mut unknown = v2.clone();
    unknown[7..10].copy_from_slice(&[0x34, 0x12, 0x7e]);
    let noise: Vec<u8> = (0..40).map(|i| ((k * 31 + i * 17) % 251) as u8).collect();
    let mut mixed = v1.clone();
    mixed.extend(&bad_crc);
    mixed.extend(&v2);
    vec![v2, v1, bad_crc, truncated, unknown, noise, mixed]
}

#[test]
fn a_flood_of_hostile_mavlink_is_counted_and_dropped_and_every_slice_is_on_time() {
    let bin = scratch("case.bin");
    let o = common::sortie(&["build", "spec/uav_case_study.mission", "-o", bin.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let port = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let log = scratch("hostile.csv");
    let url = format!("udpin:127.0.0.1:{port}");
    let child = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["onboard", bin.to_str().unwrap(), "--mavlink", &url, "--slice-ms", "100", "--slices", "40"])
        .args(["--log", log.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    std::thread::sleep(Duration::from_millis(300));
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (start, mut sent, mut peak) = (Instant::now(), 0u64, 0u64);
    let mut k = 0u64;
    while start.elapsed() < Duration::from_secs(2) {
        for d in round(k) {
            if socket.send_to(&d, ("127.0.0.1", port)).is_ok() {
                sent += 1;
            }
        }
        k += 1;
        if k.is_multiple_of(2000) {
            peak = peak.max(rss_kib(pid).unwrap_or(0));
        }
        // Paced to 10^5 datagrams a second at most.
        let due = Duration::from_secs_f64(sent as f64 / 100_000.0);
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
    }
    let rate = sent as f64 / start.elapsed().as_secs_f64();
    let o = child.wait_with_output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", String::from_utf8_lossy(&o.stderr));
    eprintln!("flood: {sent} datagrams at {rate:.0}/s, peak RSS {peak} KiB\n{out}");
    assert!(out.contains("40 slices, 0 overrun(s)"), "{out}");
    let mavlink = out.lines().find(|l| l.starts_with("mavlink:")).unwrap();
    let count = |what: &str| -> u64 {
        let at = mavlink.find(what).unwrap_or_else(|| panic!("`{what}` in {mavlink}"));
        mavlink[..at].split_whitespace().last().unwrap().trim_start_matches('(').parse().unwrap()
    };
    for what in [" bad CRC", " truncated", " unknown id", "v1 ", "v2 "] {
        let what = what.trim_end();
        let n = if what.starts_with('v') {
            let at = mavlink.find(&format!("{what} ")).unwrap();
            mavlink[at + 3..].split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap()
        } else {
            count(what)
        };
        assert!(n >= 1000, "{what}: {n} in {mavlink}");
    }
    // The valid SYS_STATUS amid the flood still reads: the gyro is healthy.
    let text = std::fs::read_to_string(&log).unwrap();
    let alarm = text.lines().next().unwrap().split(',').position(|c| c == "hm_alarm").unwrap();
    let during: Vec<&str> = text.lines().skip(6).take(15).map(|l| l.split(',').nth(alarm).unwrap()).collect();
    assert!(during.iter().all(|c| *c == "off"), "{during:?}");
    assert!(peak < 64 * 1024, "peak RSS {peak} KiB under the flood");
    assert!(rate > 20_000.0, "the flood reached only {rate:.0} datagrams/s");
}

/// `tcpout:` connects to the autopilot and frames its byte stream across reads: a landing
/// on the failing gyro comes back over the same connection.
#[test]
fn over_tcp_the_landing_is_commanded_on_the_failing_gyro() {
    use std::io::{Read, Write};
    let bin = scratch("tcp.bin");
    let o = common::sortie(&["build", "spec/uav_case_study.mission", "-o", bin.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("tcpout:{}", listener.local_addr().unwrap());
    let child = Command::new(env!("CARGO_BIN_EXE_sortie"))
        .args(["onboard", bin.to_str().unwrap(), "--mavlink", &url, "--slice-ms", "100", "--slices", "20"])
        .args(["--command", "--log", scratch("tcp.csv").to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (mut stream, _) = listener.accept().unwrap();
    stream.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
    let (start, mut heard, mut k) = (Instant::now(), Vec::new(), 0u64);
    while start.elapsed() < Duration::from_millis(1800) {
        let [status, beat] = [&round(k)[0], &round(k)[1]];
        let mut bytes = if start.elapsed() > Duration::from_millis(800) {
            // The same SYS_STATUS with the gyro's health bit cleared.
            let h = MavHeader { system_id: 1, component_id: 1, sequence: k as u8 };
            let gyro = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO;
            encode(
                MavlinkVersion::V2,
                h,
                &MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                    onboard_control_sensors_present: gyro,
                    onboard_control_sensors_enabled: gyro,
                    // (The crate's default bitmap is the first flag, the gyro's.)
                    onboard_control_sensors_health: MavSysStatusSensor::empty(),
                    ..Default::default()
                }),
            )
        } else {
            status.clone()
        };
        bytes.extend(beat);
        // Split across writes, so frames straddle the reader's reads.
        let (a, b) = bytes.split_at(bytes.len() / 3);
        stream.write_all(a).unwrap();
        stream.flush().unwrap();
        std::thread::sleep(Duration::from_millis(10));
        stream.write_all(b).unwrap();
        let mut buf = [0u8; 4096];
        if let Ok(n) = stream.read(&mut buf) {
            heard.extend_from_slice(&buf[..n]);
        }
        k += 1;
        std::thread::sleep(Duration::from_millis(40));
    }
    let mut counts = sortie::onboard::frame::Counts::default();
    let mut lands = 0;
    sortie::onboard::frame::frames(&heard, &mut counts, |_, m| {
        if let MavMessage::COMMAND_LONG(c) = m {
            lands += usize::from(c.command as u16 == 21);
        }
    });
    let o = child.wait_with_output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", String::from_utf8_lossy(&o.stderr));
    let log = std::fs::read_to_string(scratch("tcp.csv")).unwrap();
    assert!(lands >= 1, "no MAV_CMD_NAV_LAND came back over TCP: {counts:?}\n{out}\n{log}");
    assert!(out.contains("dropped 0:"), "a byte stream split across reads loses no frame: {out}");
}
