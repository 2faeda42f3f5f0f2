//! `sortie onboard`'s own cost per slice on the case study, vision aside: a SYS_STATUS taken
//! into the slice, the telemetry rules read, the bundle's engine stepped, the decision
//! published over UDP loopback (NAMED_VALUE_INTs, the HEARTBEAT once a second), and the
//! flight-log row formatted (into a sink). Warm: the flight is built once, then every
//! iteration is one slice. The gyro's health alternates every 50 slices, so the landing's
//! COMMAND_LONG and the STATUSTEXTs are in the figure too.
//! Run: `cargo bench --bench onboard`; figures in BENCHMARKS.md.

use criterion::{Criterion, criterion_group, criterion_main};
use mavlink::MavHeader;
use mavlink::ardupilotmega::{MavMessage, MavSysStatusSensor, SYS_STATUS_DATA};
use sortie::onboard::link::{Endpoint, Link, Received};
use sortie::onboard::log::FlightLog;
use sortie::onboard::measure::Measures;
use sortie::onboard::{COMPONENT_ID, Flight, Options};
use std::time::{Duration, Instant};

fn status(healthy: bool) -> MavMessage {
    let gyro = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO;
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: gyro,
        onboard_control_sensors_enabled: gyro,
        onboard_control_sensors_health: if healthy { gyro } else { MavSysStatusSensor::empty() },
        ..Default::default()
    })
}

fn bench(c: &mut Criterion) {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/spec/uav_case_study.mission")).unwrap();
    let model = sortie::pipeline::load_model(&src).unwrap().0;
    let engine = sortie::engine::Engine::new(&model).unwrap();
    // A peer that listens and never answers: sends cost what they cost on a real link.
    let peer = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let endpoint: Endpoint = format!("udpout:{}", peer.local_addr().unwrap()).parse().unwrap();
    let link = Link::open(&endpoint, 1, COMPONENT_ID).unwrap();
    let opts = Options { live: true, attempts: 3, slice: Duration::from_millis(100), slices: None };
    let mut flight = Flight::new(&model, engine, link, Measures::default(), opts);
    let mut log = FlightLog::new(std::io::sink(), &model.dbn).unwrap();
    let header = MavHeader { system_id: 1, component_id: 1, sequence: 0 };
    let mut t = 0u64;
    c.bench_function("onboard slice (case study, telemetry + decision + publish + log)", |b| {
        b.iter(|| {
            let healthy = (t / 50).is_multiple_of(2);
            flight.take(Received { at: Instant::now(), header, msg: status(healthy) });
            let r = flight.conclude(t).unwrap();
            log.row(&model.dbn, &r).unwrap();
            t += 1;
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(200).measurement_time(Duration::from_secs(5));
    targets = bench
}
criterion_main!(benches);
