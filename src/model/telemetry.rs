//! What the autopilot says to the DBN, and what a scenario asks of the autopilot: the
//! spec's `telemetry` block and the scenarios' `command` clauses, resolved. `sortie onboard`
//! reads them (from the spec a bundle carries); the names here are the spec's, the numbers
//! MAVLink's (`common.xml`), so the tables below are the one place the two meet.

/// The `telemetry` block: rules that set observed variables from MAVLink messages, and the
/// names of the `NAMED_VALUE_FLOAT`s that carry the measures of detectors of one's own.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// At most one rule per variable, in written order.
    pub rules: Vec<Rule>,
    /// The `measure TASK named "NAME"` lines: (index into `Model::tasks`, MAVLink name),
    /// sorted by task.
    pub measures: Vec<(usize, String)>,
}

impl Telemetry {
    /// Whether the spec wrote a `telemetry` block with any rule.
    pub fn is_empty(&self) -> bool {
        self.rules.is_empty()
    }

    /// The `NAMED_VALUE_FLOAT` name of each task without a vision kind that has one: the
    /// declared name, else the task's name cut to MAVLink's 10 bytes, unless another task
    /// would share it (then neither has one: a name must say whose measure it is).
    pub fn value_names(&self, tasks: &[super::Task]) -> Vec<(usize, String)> {
        let cut = |n: &str| {
            let mut end = n.len().min(MAX_VALUE_NAME);
            while !n.is_char_boundary(end) {
                end -= 1;
            }
            n[..end].to_string()
        };
        let mut named = self.measures.clone();
        let open: Vec<(usize, String)> = (0..tasks.len())
            .filter(|&t| tasks[t].kind.is_none() && !named.iter().any(|(u, _)| *u == t))
            .map(|t| (t, cut(&tasks[t].name)))
            .collect();
        for (t, n) in &open {
            let shared = open.iter().filter(|(_, m)| m == n).count() > 1 || self.measures.iter().any(|(_, m)| m == n);
            if !shared && !n.is_empty() && n.is_ascii() {
                named.push((*t, n.clone()));
            }
        }
        named.sort();
        named
    }
}

/// `VAR STATE when CONDITION [else STATE]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Rule {
    /// The DBN variable (a sensor or a source).
    pub var: usize,
    /// The state while the condition holds.
    pub state: u16,
    /// The state otherwise.
    pub otherwise: u16,
    /// Whether `else` was written (a two-state variable may leave it out).
    pub explicit_else: bool,
    /// The condition.
    pub condition: Condition,
}

/// What a rule tests. A condition on a message that did not arrive in the slice has no
/// value, so its variable is unobserved that slice (the watchdog's rule).
#[derive(Clone, Debug, PartialEq)]
pub enum Condition {
    /// `sys_status unhealthy [{BITS}]`: some sensor of `mask` (all when 0) is present and
    /// enabled and not healthy.
    Unhealthy(u32),
    /// `MESSAGE.FIELD below|above VALUE`.
    Compare {
        /// The field.
        field: Field,
        /// `above` rather than `below`.
        above: bool,
        /// The threshold, in the field's MAVLink unit (exact, as written).
        value: super::Q,
    },
    /// `heartbeat missing N`: no autopilot HEARTBEAT in the last N slices. Always observed.
    HeartbeatMissing(u32),
}

/// The telemetry fields a rule may compare, each with its message and unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// `sys_status.battery_remaining`: percent; -1 (not estimated) is no value.
    SysBatteryRemaining,
    /// `sys_status.voltage_battery`: mV; 65535 (not sent) is no value.
    SysVoltageBattery,
    /// `sys_status.load`: main-loop use in per mille.
    SysLoad,
    /// `sys_status.drop_rate_comm`: dropped packets in centi-percent.
    SysDropRateComm,
    /// `battery_status.battery_remaining`: percent; -1 is no value.
    BatteryRemaining,
    /// `gps_raw_int.fix_type`: 0 no GPS, 1 no fix, 2 2D, 3 3D, ...
    GpsFixType,
    /// `gps_raw_int.satellites_visible`: 255 (unknown) is no value.
    GpsSatellites,
    /// `gps_raw_int.eph`: HDOP x 100; 65535 (unknown) is no value.
    GpsEph,
}

/// Every field, with its spec spelling (`message.field`) and its unit.
pub const FIELDS: &[(Field, &str, &str, &str)] = &[
    (Field::SysBatteryRemaining, "sys_status", "battery_remaining", "%"),
    (Field::SysVoltageBattery, "sys_status", "voltage_battery", "mV"),
    (Field::SysLoad, "sys_status", "load", "per mille"),
    (Field::SysDropRateComm, "sys_status", "drop_rate_comm", "centi-%"),
    (Field::BatteryRemaining, "battery_status", "battery_remaining", "%"),
    (Field::GpsFixType, "gps_raw_int", "fix_type", "0-8"),
    (Field::GpsSatellites, "gps_raw_int", "satellites_visible", "count"),
    (Field::GpsEph, "gps_raw_int", "eph", "HDOP x 100"),
];

impl Field {
    /// `message.field`, as the spec writes it.
    pub fn name(self) -> String {
        let (_, m, f, _) = FIELDS.iter().find(|x| x.0 == self).expect("every field is in FIELDS");
        format!("{m}.{f}")
    }

    /// The field spelt `message`.`field`.
    pub fn parse(message: &str, field: &str) -> Option<Field> {
        FIELDS.iter().find(|x| x.1 == message && x.2 == field).map(|x| x.0)
    }
}

/// `MAV_SYS_STATUS_SENSOR` bits by the names the spec writes (MAVLink's, without the
/// prefix, lower case, `3D_` dropped so that each is an identifier).
pub const SENSOR_BITS: &[(&str, u32)] = &[
    ("gyro", 1),
    ("accel", 2),
    ("mag", 4),
    ("absolute_pressure", 8),
    ("differential_pressure", 16),
    ("gps", 32),
    ("optical_flow", 64),
    ("vision_position", 128),
    ("laser_position", 256),
    ("external_ground_truth", 512),
    ("angular_rate_control", 1024),
    ("attitude_stabilization", 2048),
    ("yaw_position", 4096),
    ("z_altitude_control", 8192),
    ("xy_position_control", 16384),
    ("motor_outputs", 32768),
    ("rc_receiver", 65536),
    ("gyro2", 131072),
    ("accel2", 262144),
    ("mag2", 524288),
    ("geofence", 1 << 20),
    ("ahrs", 1 << 21),
    ("terrain", 1 << 22),
    ("reverse_motor", 1 << 23),
    ("logging", 1 << 24),
    ("battery", 1 << 25),
    ("proximity", 1 << 26),
    ("satcom", 1 << 27),
    ("prearm_check", 1 << 28),
    ("obstacle_avoidance", 1 << 29),
    ("propulsion", 1 << 30),
];

/// The names of the bits set in `mask`, in table order.
pub fn bit_names(mask: u32) -> Vec<&'static str> {
    SENSOR_BITS.iter().filter(|(_, b)| mask & b != 0).map(|(n, _)| *n).collect()
}

/// What a scenario asks the autopilot when it is entered (`command ...`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// `land`: `MAV_CMD_NAV_LAND` where the vehicle is.
    Land,
    /// `return_to_launch`: `MAV_CMD_NAV_RETURN_TO_LAUNCH`.
    ReturnToLaunch,
    /// `loiter`: `MAV_CMD_NAV_LOITER_UNLIM` where the vehicle is.
    Loiter,
    /// `hold`: `MAV_CMD_DO_PAUSE_CONTINUE` (pause the mission).
    Hold,
    /// `mode NAME|N`: `MAV_CMD_DO_SET_MODE` with this custom mode.
    Mode(u32),
    /// `none`: nothing (written out, so that `check` does not warn).
    Nothing,
}

/// The `MAV_CMD` ids the commands send.
pub mod mav_cmd {
    /// `MAV_CMD_NAV_LOITER_UNLIM`.
    pub const NAV_LOITER_UNLIM: u16 = 17;
    /// `MAV_CMD_NAV_RETURN_TO_LAUNCH`.
    pub const NAV_RETURN_TO_LAUNCH: u16 = 20;
    /// `MAV_CMD_NAV_LAND`.
    pub const NAV_LAND: u16 = 21;
    /// `MAV_CMD_DO_SET_MODE`.
    pub const DO_SET_MODE: u16 = 176;
    /// `MAV_CMD_DO_PAUSE_CONTINUE`.
    pub const DO_PAUSE_CONTINUE: u16 = 193;
}

/// ArduCopter's flight modes (`custom_mode`), the names `command mode NAME` accepts.
pub const COPTER_MODES: &[(&str, u32)] = &[
    ("stabilize", 0),
    ("acro", 1),
    ("alt_hold", 2),
    ("auto", 3),
    ("guided", 4),
    ("loiter", 5),
    ("rtl", 6),
    ("circle", 7),
    ("land", 9),
    ("drift", 11),
    ("sport", 13),
    ("flip", 14),
    ("autotune", 15),
    ("poshold", 16),
    ("brake", 17),
    ("throw", 18),
    ("avoid_adsb", 19),
    ("guided_nogps", 20),
    ("smart_rtl", 21),
    ("flowhold", 22),
    ("follow", 23),
    ("zigzag", 24),
    ("systemid", 25),
    ("autorotate", 26),
    ("auto_rtl", 27),
];

impl Command {
    /// The `MAV_CMD` and its seven parameters, or `None` for `Nothing`.
    pub fn mavlink(self) -> Option<(u16, [f32; 7])> {
        // DO_SET_MODE's param1 is MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (1).
        Some(match self {
            Command::Land => (mav_cmd::NAV_LAND, [0.0; 7]),
            Command::ReturnToLaunch => (mav_cmd::NAV_RETURN_TO_LAUNCH, [0.0; 7]),
            Command::Loiter => (mav_cmd::NAV_LOITER_UNLIM, [0.0; 7]),
            Command::Hold => (mav_cmd::DO_PAUSE_CONTINUE, [0.0; 7]),
            Command::Mode(m) => (mav_cmd::DO_SET_MODE, [1.0, m as f32, 0.0, 0.0, 0.0, 0.0, 0.0]),
            Command::Nothing => return None,
        })
    }

    /// The spec's spelling (`land`, `mode 4`).
    pub fn spelling(self) -> String {
        match self {
            Command::Land => "land".into(),
            Command::ReturnToLaunch => "return_to_launch".into(),
            Command::Loiter => "loiter".into(),
            Command::Hold => "hold".into(),
            Command::Mode(m) => match COPTER_MODES.iter().find(|x| x.1 == m) {
                Some((name, _)) => format!("mode {name}"),
                None => format!("mode {m}"),
            },
            Command::Nothing => "none".into(),
        }
    }
}

/// The actions `command` accepts.
pub const COMMAND_ACTIONS: &[&str] = &["land", "return_to_launch", "loiter", "hold", "mode", "none"];

/// The longest `NAMED_VALUE_FLOAT` name (MAVLink's `char[10]`).
pub const MAX_VALUE_NAME: usize = 10;

/// The longest `heartbeat missing` window, in slices.
pub const MAX_HEARTBEAT_SLICES: u64 = 3600;
