//! What a scenario asks of the autopilot, carried through to its `COMMAND_ACK`: sent when
//! the scenario is entered, resent each slice without an answer (with MAVLink's
//! `confirmation` counting the resends) up to a bound, then given up as failed. Without
//! `--command` the same decisions are only announced. Pure state: the slice loop sends.

use crate::model::telemetry::Command;

/// `MAV_RESULT` values, by name (for the log).
pub fn result_name(result: u8) -> &'static str {
    match result {
        0 => "accepted",
        1 => "temporarily_rejected",
        2 => "denied",
        3 => "unsupported",
        4 => "failed",
        5 => "in_progress",
        6 => "cancelled",
        _ => "refused",
    }
}

/// What happened to the command this slice.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// Sent (`attempt` 1 is the first transmission).
    Sent {
        /// The command.
        command: Command,
        /// 1, 2, ...
        attempt: u32,
    },
    /// Would have been sent, but commands are off (no `--command`).
    Announced(Command),
    /// The autopilot accepted it.
    Accepted(Command),
    /// The autopilot answered with a refusal (`MAV_RESULT`).
    Refused(Command, u8),
    /// No answer after every attempt.
    Failed(Command, u32),
    /// Replaced by a newer scenario's command before an answer came.
    Superseded(Command),
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Event::Sent { command, attempt } => write!(f, "{} sent (attempt {attempt})", command.spelling()),
            Event::Announced(c) => write!(f, "{} not sent (no --command)", c.spelling()),
            Event::Accepted(c) => write!(f, "{} accepted", c.spelling()),
            Event::Refused(c, r) => write!(f, "{} refused: {}", c.spelling(), result_name(*r)),
            Event::Failed(c, n) => write!(f, "{} failed: no COMMAND_ACK after {n} attempts", c.spelling()),
            Event::Superseded(c) => write!(f, "{} superseded before its ACK", c.spelling()),
        }
    }
}

/// The command in flight and the policy.
#[derive(Clone, Debug)]
pub struct Commander {
    live: bool,
    attempts: u32,
    pending: Option<(Command, u32)>,
}

impl Commander {
    /// `live`: send (else announce); `attempts`: transmissions before giving up (>= 1).
    pub fn new(live: bool, attempts: u32) -> Commander {
        Commander { live, attempts: attempts.max(1), pending: None }
    }

    /// The command awaiting its ACK, with the transmissions so far.
    pub fn pending(&self) -> Option<(Command, u32)> {
        self.pending
    }

    /// A scenario with `command` was entered.
    pub fn enter(&mut self, command: Command, events: &mut Vec<Event>) {
        if command == Command::Nothing {
            return;
        }
        if let Some((old, _)) = self.pending.take() {
            events.push(Event::Superseded(old));
        }
        if self.live {
            self.pending = Some((command, 1));
            events.push(Event::Sent { command, attempt: 1 });
        } else {
            events.push(Event::Announced(command));
        }
    }

    /// A slice passed without the ACK: resend, or give up after the last attempt.
    pub fn tick(&mut self, events: &mut Vec<Event>) {
        let Some((command, sent)) = self.pending else { return };
        if sent >= self.attempts {
            self.pending = None;
            events.push(Event::Failed(command, sent));
        } else {
            self.pending = Some((command, sent + 1));
            events.push(Event::Sent { command, attempt: sent + 1 });
        }
    }

    /// A `COMMAND_ACK` for MAVLink command `id` with `result`. `in_progress` keeps waiting
    /// without resending; an ACK for another command is not ours.
    pub fn ack(&mut self, id: u16, result: u8, events: &mut Vec<Event>) {
        let Some((command, _)) = self.pending else { return };
        if command.mavlink().map(|(c, _)| c) != Some(id) {
            return;
        }
        match result {
            0 => events.push(Event::Accepted(command)),
            5 => {
                // In progress: the autopilot has it; stop resending.
                self.attempts = u32::MAX;
                return;
            }
            r => events.push(Event::Refused(command, r)),
        }
        self.pending = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_command_is_resent_until_acknowledged_and_given_up_after_its_attempts() {
        let mut c = Commander::new(true, 3);
        let mut ev = Vec::new();
        c.enter(Command::Land, &mut ev);
        c.tick(&mut ev);
        c.ack(21, 0, &mut ev);
        c.tick(&mut ev);
        assert_eq!(
            ev,
            [
                Event::Sent { command: Command::Land, attempt: 1 },
                Event::Sent { command: Command::Land, attempt: 2 },
                Event::Accepted(Command::Land)
            ]
        );
        ev.clear();
        c.enter(Command::ReturnToLaunch, &mut ev);
        for _ in 0..3 {
            c.tick(&mut ev);
        }
        assert_eq!(ev.last(), Some(&Event::Failed(Command::ReturnToLaunch, 3)));
        assert_eq!(ev.len(), 4, "{ev:?}");
        assert_eq!(c.pending(), None);
    }

    #[test]
    fn without_command_nothing_is_pending_and_a_refusal_stops_the_resends() {
        let mut c = Commander::new(false, 3);
        let mut ev = Vec::new();
        c.enter(Command::Land, &mut ev);
        c.tick(&mut ev);
        assert_eq!(ev, [Event::Announced(Command::Land)]);
        let mut c = Commander::new(true, 3);
        ev.clear();
        c.enter(Command::Land, &mut ev);
        c.ack(20, 0, &mut ev);
        c.ack(21, 2, &mut ev);
        c.tick(&mut ev);
        assert_eq!(ev, [Event::Sent { command: Command::Land, attempt: 1 }, Event::Refused(Command::Land, 2)]);
    }
}
