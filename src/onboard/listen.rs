//! A slice's telemetry turned into evidence: the last message of each kind that arrived in
//! the slice, read through the spec's `telemetry` rules. A rule whose message did not arrive
//! leaves its variable unobserved; `heartbeat missing N` counts slices without one.

use crate::model::telemetry::{Condition, Field, Telemetry};
use crate::model::{Model, Reads, VarKind};
use mavlink::ardupilotmega::{
    BATTERY_STATUS_DATA, GPS_RAW_INT_DATA, MavAutopilot, MavMessage, MavType, SYS_STATUS_DATA,
};
use std::time::Instant;

/// This slice's messages, and the heartbeat count across slices.
#[derive(Debug, Default)]
pub struct Listener {
    sys_status: Option<(SYS_STATUS_DATA, Instant)>,
    battery: Option<(BATTERY_STATUS_DATA, Instant)>,
    gps: Option<(GPS_RAW_INT_DATA, Instant)>,
    /// This slice's `NAMED_VALUE_FLOAT`s: (name, value).
    values: Vec<(String, f64)>,
    heartbeat: bool,
    since_heartbeat: u32,
    /// The autopilot's (system, component), from its first HEARTBEAT.
    pub autopilot: Option<(u8, u8)>,
}

/// One sensor's or source's reading this slice, with when the message behind it arrived.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// The DBN variable.
    pub var: usize,
    /// Its state.
    pub state: u16,
    /// When the message arrived (none for a missing heartbeat).
    pub at: Option<Instant>,
}

fn value_name(chars: &[u8]) -> String {
    let end = chars.iter().position(|&c| c == 0).unwrap_or(chars.len());
    String::from_utf8_lossy(&chars[..end]).into_owned()
}

impl Listener {
    /// Takes one message from (system, component). Our own messages echoed back are not
    /// telemetry; a HEARTBEAT counts when it comes from a flight controller.
    pub fn take(&mut self, from: (u8, u8), msg: &MavMessage, at: Instant) {
        match msg {
            MavMessage::HEARTBEAT(h) => {
                let controller = h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
                    && h.mavtype != MavType::MAV_TYPE_ONBOARD_CONTROLLER
                    && h.mavtype != MavType::MAV_TYPE_GCS;
                if controller && self.autopilot.is_none_or(|a| a == from) {
                    self.autopilot = Some(from);
                    self.heartbeat = true;
                }
            }
            // Once the autopilot is known, telemetry from another vehicle is not ours.
            _ if self.autopilot.is_some_and(|(sys, _)| sys != from.0) => {}
            MavMessage::SYS_STATUS(s) => self.sys_status = Some((s.clone(), at)),
            MavMessage::BATTERY_STATUS(b) => self.battery = Some((b.clone(), at)),
            MavMessage::GPS_RAW_INT(g) => self.gps = Some((g.clone(), at)),
            MavMessage::NAMED_VALUE_FLOAT(v) if v.value.is_finite() => {
                let name = value_name(&v.name[..]);
                self.values.retain(|(n, _)| *n != name);
                self.values.push((name, f64::from(v.value)));
            }
            _ => {}
        }
    }

    fn field(&self, field: Field) -> Option<(f64, Instant)> {
        let sys = self.sys_status.as_ref();
        let known = |v: f64, unknown: f64| (v != unknown).then_some(v);
        let (v, at) = match field {
            Field::SysBatteryRemaining => sys.map(|(s, at)| (known(f64::from(s.battery_remaining), -1.0), *at))?,
            Field::SysVoltageBattery => sys.map(|(s, at)| (known(f64::from(s.voltage_battery), 65535.0), *at))?,
            Field::SysLoad => sys.map(|(s, at)| (Some(f64::from(s.load)), *at))?,
            Field::SysDropRateComm => sys.map(|(s, at)| (Some(f64::from(s.drop_rate_comm)), *at))?,
            Field::BatteryRemaining => {
                self.battery.as_ref().map(|(b, at)| (known(f64::from(b.battery_remaining), -1.0), *at))?
            }
            Field::GpsFixType => self.gps.as_ref().map(|(g, at)| (Some(g.fix_type as u8 as f64), *at))?,
            Field::GpsSatellites => {
                self.gps.as_ref().map(|(g, at)| (known(f64::from(g.satellites_visible), 255.0), *at))?
            }
            Field::GpsEph => self.gps.as_ref().map(|(g, at)| (known(f64::from(g.eph), 65535.0), *at))?,
        };
        Some((v?, at))
    }

    /// Whether `condition` holds this slice, with when its message arrived; `None`: no
    /// message, no reading.
    fn holds(&self, condition: &Condition) -> Option<(bool, Option<Instant>)> {
        match condition {
            Condition::HeartbeatMissing(n) => {
                let missing = if self.heartbeat { 0 } else { self.since_heartbeat + 1 };
                Some((missing >= *n, None))
            }
            Condition::Unhealthy(mask) => {
                let (s, at) = self.sys_status.as_ref()?;
                let mask = if *mask == 0 { u32::MAX } else { *mask };
                let on = s.onboard_control_sensors_present.bits() & s.onboard_control_sensors_enabled.bits();
                let bad = on & !s.onboard_control_sensors_health.bits() & mask;
                Some((bad != 0, Some(*at)))
            }
            Condition::Compare { field, above, value } => {
                let (v, at) = self.field(*field)?;
                let x = crate::model::num::to_f64(value);
                Some((if *above { v > x } else { v < x }, Some(at)))
            }
        }
    }

    /// The slice is over: the rules' readings, then a fresh slice.
    pub fn conclude(&mut self, telemetry: &Telemetry) -> Vec<Reading> {
        let out = telemetry
            .rules
            .iter()
            .filter_map(|r| {
                let (on, at) = self.holds(&r.condition)?;
                Some(Reading { var: r.var, state: if on { r.state } else { r.otherwise }, at })
            })
            .collect();
        self.since_heartbeat = if self.heartbeat { 0 } else { self.since_heartbeat.saturating_add(1) };
        self.heartbeat = false;
        self.sys_status = None;
        self.battery = None;
        self.gps = None;
        out
    }

    /// This slice's `NAMED_VALUE_FLOAT` called `name`, taken (a value counts once).
    pub fn take_value(&mut self, name: &str) -> Option<f64> {
        let k = self.values.iter().position(|(n, _)| n == name)?;
        Some(self.values.swap_remove(k).1)
    }

    /// Forgets the slice's values no task claimed.
    pub fn clear_values(&mut self) {
        self.values.clear();
    }
}

/// The sensors a task of one's own feeds: (task, variable) for every sensor that reads a
/// task without a vision kind and thresholds it.
pub fn measured_sensors(model: &Model) -> Vec<(usize, usize)> {
    let net = &model.dbn;
    (0..net.vars.len())
        .filter_map(|v| {
            let x = &net.vars[v];
            let Some(Reads::Task(t, _)) = x.reads else { return None };
            (x.kind == VarKind::Sensor && model.tasks[t].kind.is_none() && x.above.is_some()).then_some((t, v))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::telemetry::Rule;
    use mavlink::ardupilotmega::{GpsFixType, HEARTBEAT_DATA, MavSysStatusSensor};

    fn rule(condition: Condition) -> Rule {
        Rule { var: 0, state: 1, otherwise: 0, explicit_else: false, condition }
    }

    fn states(l: &mut Listener, rules: Vec<Rule>) -> Vec<Option<u16>> {
        let t = Telemetry { rules, measures: vec![] };
        let got = l.conclude(&t);
        (0..t.rules.len()).map(|k| got.iter().find(|r| r.var == k).map(|r| r.state)).collect()
    }

    fn q(x: i64) -> crate::model::Q {
        crate::model::Q::from_integer(x.into())
    }

    #[test]
    fn fields_read_in_their_units_and_unknown_values_are_no_reading() {
        let now = Instant::now();
        let cmp = |field, above, x| rule(Condition::Compare { field, above, value: q(x) });
        let mut rules = vec![
            cmp(Field::BatteryRemaining, false, 20),
            cmp(Field::GpsFixType, false, 3),
            cmp(Field::GpsSatellites, true, 5),
            cmp(Field::SysVoltageBattery, false, 11000),
        ];
        rules.iter_mut().enumerate().for_each(|(k, r)| r.var = k);
        let mut l = Listener::default();
        let battery = BATTERY_STATUS_DATA { battery_remaining: 15, ..Default::default() };
        let gps = GPS_RAW_INT_DATA {
            fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
            satellites_visible: 255,
            ..Default::default()
        };
        let sys = SYS_STATUS_DATA { voltage_battery: 65535, ..Default::default() };
        for m in [MavMessage::BATTERY_STATUS(battery), MavMessage::GPS_RAW_INT(gps), MavMessage::SYS_STATUS(sys)] {
            l.take((1, 1), &m, now);
        }
        assert_eq!(states(&mut l, rules.clone()), [Some(1), Some(0), None, None]);
        // A slice without the messages reads nothing.
        assert_eq!(states(&mut l, rules), [None, None, None, None]);
    }

    #[test]
    fn health_bits_count_only_present_and_enabled_sensors_of_the_mask() {
        let (gyro, mag) =
            (MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO, MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG);
        let sys = SYS_STATUS_DATA {
            onboard_control_sensors_present: gyro | mag,
            onboard_control_sensors_enabled: gyro,
            onboard_control_sensors_health: MavSysStatusSensor::empty(),
            ..Default::default()
        };
        let mut l = Listener::default();
        let cases = [(0, Some(1)), (gyro.bits(), Some(1)), (mag.bits(), Some(0))];
        for (mask, want) in cases {
            l.take((1, 1), &MavMessage::SYS_STATUS(sys.clone()), Instant::now());
            assert_eq!(states(&mut l, vec![rule(Condition::Unhealthy(mask))]), [want], "mask {mask}");
        }
    }

    #[test]
    fn a_heartbeat_missing_for_n_slices_is_a_lost_link_and_another_vehicle_is_ignored() {
        let beat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            ..Default::default()
        });
        let mut l = Listener::default();
        let lost = || vec![rule(Condition::HeartbeatMissing(2))];
        l.take((1, 1), &beat, Instant::now());
        assert_eq!(states(&mut l, lost()), [Some(0)]);
        l.take((2, 1), &beat, Instant::now());
        assert_eq!(states(&mut l, lost()), [Some(0)], "one slice without our autopilot's");
        assert_eq!(states(&mut l, lost()), [Some(1)], "two slices");
        l.take((1, 1), &beat, Instant::now());
        assert_eq!(states(&mut l, lost()), [Some(0)]);
    }
}
