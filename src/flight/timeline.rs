//! A timeline of world events, from which `sortie vision synth --mission` renders a sortie
//! (`render`). CSV, one event per line, `#` comments:
//!
//! ```text
//! start,end,event,what
//! 0,10,flight,
//! 4,5,obstacle,front
//! 8,10,observe,hm_alarm=on
//! ```
//!
//! Times are seconds from take-off, each event holding over `[start, end)`. Events:
//! `flight` (exactly once, from 0: the sortie's length), `obstacle CAMERA` (a large object
//! crossing the camera's view), `target CAMERA` (a small dark object moving slowly, as a
//! person or vehicle on the ground image), `link_loss CAMERA` (the camera delivers no
//! frames), `observe VAR=STATE` (a non-vision source of the spec reads STATE; outside its
//! events it reads its first state, the nominal one).

use crate::model::{CameraId, Model, VarKind};

/// What happens.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The sortie's length.
    Flight,
    /// A large object crossing a camera's view.
    Obstacle(CameraId),
    /// A small object moving slowly in a camera's view.
    Target(CameraId),
    /// A camera delivers no frames.
    LinkLoss(CameraId),
    /// A DBN source or signal sensor reads a state.
    Observe {
        /// The DBN variable.
        var: usize,
        /// Its state.
        state: u16,
    },
}

/// One line of the timeline.
#[derive(Clone, Debug, PartialEq)]
pub struct Span {
    /// Start, seconds.
    pub start: f64,
    /// End (exclusive), seconds.
    pub end: f64,
    /// What.
    pub event: Event,
}

impl Span {
    /// Whether the event holds at time `s` (seconds).
    pub fn holds(&self, s: f64) -> bool {
        self.start <= s && s < self.end
    }
}

/// A parsed timeline.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    /// Seconds from take-off to landing.
    pub length_s: f64,
    /// Every event but `flight`, in file order.
    pub events: Vec<Span>,
}

/// A timeline line that does not parse or names what the spec lacks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TimelineError {
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for TimelineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

impl std::error::Error for TimelineError {}

/// The longest sortie a timeline may describe: a day.
pub const MAX_LENGTH_S: f64 = 86_400.0;

impl Timeline {
    /// Parses `src` against `model` (its cameras and variables).
    pub fn parse(src: &str, model: &Model) -> Result<Timeline, TimelineError> {
        let mut length = None;
        let mut events = Vec::new();
        let mut header = false;
        for (k, raw) in src.lines().enumerate() {
            let line = k + 1;
            let err = |message: String| TimelineError { line, message };
            let text = raw.split('#').next().unwrap_or("").trim();
            if text.is_empty() {
                continue;
            }
            let cells: Vec<&str> = text.split(',').map(str::trim).collect();
            if !header {
                if cells != ["start", "end", "event", "what"] {
                    return Err(err(format!("expected the header `start,end,event,what`, found `{text}`")));
                }
                header = true;
                continue;
            }
            let [start, end, event, what] = cells[..] else {
                return Err(err(format!("expected 4 cells `start,end,event,what`, found {}", cells.len())));
            };
            let time = |cell: &str, which: &str| -> Result<f64, TimelineError> {
                match cell.parse::<f64>() {
                    Ok(v) if v.is_finite() && (0.0..=MAX_LENGTH_S).contains(&v) => Ok(v),
                    _ => Err(err(format!("{which} `{cell}` is not a time in seconds from 0 to {MAX_LENGTH_S}"))),
                }
            };
            let (start, end) = (time(start, "start")?, time(end, "end")?);
            if end <= start {
                return Err(err(format!("the event ends at {end} s, not after its start at {start} s")));
            }
            let camera = |what: &str| -> Result<CameraId, TimelineError> {
                model.cameras.iter().position(|c| c.name == what).map(CameraId).ok_or_else(|| {
                    let names: Vec<&str> = model.cameras.iter().map(|c| c.name.as_str()).collect();
                    err(format!("`{what}` is not a camera of the spec (it has {})", names.join(", ")))
                })
            };
            let event = match event {
                "flight" => {
                    if start != 0.0 {
                        return Err(err("the flight starts at 0".into()));
                    }
                    if length.replace(end).is_some() {
                        return Err(err("a second `flight` line".into()));
                    }
                    continue;
                }
                "obstacle" => Event::Obstacle(camera(what)?),
                "target" => Event::Target(camera(what)?),
                "link_loss" => Event::LinkLoss(camera(what)?),
                "observe" => observe(model, what).map_err(err)?,
                other => {
                    return Err(err(format!(
                        "unknown event `{other}`; expected `flight`, `obstacle`, `target`, `link_loss` or `observe`"
                    )));
                }
            };
            events.push(Span { start, end, event });
        }
        let length_s =
            length.ok_or(TimelineError { line: 1, message: "no `flight` line gives the sortie's length".into() })?;
        Ok(Timeline { length_s, events })
    }

    /// The variables some `observe` event names, in variable order: the sources file's
    /// columns.
    pub fn observed(&self) -> Vec<usize> {
        let mut vars: Vec<usize> = self
            .events
            .iter()
            .filter_map(|e| if let Event::Observe { var, .. } = e.event { Some(var) } else { None })
            .collect();
        vars.sort();
        vars.dedup();
        vars
    }

    /// Variable `var`'s state at time `s`: the last `observe` event holding then, else its
    /// first state.
    pub fn state_at(&self, var: usize, s: f64) -> u16 {
        self.events
            .iter()
            .rev()
            .find_map(|e| match e.event {
                Event::Observe { var: v, state } if v == var && e.holds(s) => Some(state),
                _ => None,
            })
            .unwrap_or(0)
    }

    /// Whether camera `c` delivers frames at time `s`.
    pub fn linked(&self, c: CameraId, s: f64) -> bool {
        !self.events.iter().any(|e| e.event == Event::LinkLoss(c) && e.holds(s))
    }
}

/// `VAR=STATE` on a variable the loop does not compute from frames.
fn observe(model: &Model, what: &str) -> Result<Event, String> {
    let (name, state) = what.split_once('=').ok_or_else(|| format!("expected `VAR=STATE`, found `{what}`"))?;
    let net = &model.dbn;
    let var = net.var_index(name.trim()).ok_or_else(|| format!("`{name}` is not a variable of the spec's network"))?;
    let v = &net.vars[var];
    if !matches!(v.kind, VarKind::Sensor | VarKind::Source) {
        return Err(format!("`{name}` is not observed (a {} variable)", v.kind.keyword()));
    }
    if model.from_vision(var) {
        return Err(format!("`{name}` reads a vision task, so the frames give it; render the event that it sees"));
    }
    let state = v
        .states
        .iter()
        .position(|s| s == state.trim())
        .ok_or_else(|| format!("`{state}` is not a state of `{name}` ({})", v.states.join(", ")))?;
    Ok(Event::Observe { var, state: state as u16 })
}
