//! One slice of a flight: evidence from the listener and the measures, the engine's step,
//! the command it implies, and what sortie tells the autopilot about it.

use super::command::Event;
use super::{Flight, FlightError, SliceRecord};
use crate::model::telemetry::Command;
use mavlink::ardupilotmega::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavSeverity, MavState, MavType,
    NAMED_VALUE_INT_DATA, STATUSTEXT_DATA,
};
use std::time::{Duration, Instant};

impl Flight<'_> {
    /// Concludes slice `t` with what was taken since the last: evidence, the decision, the
    /// command it implies, what is published. `fly` calls it at each deadline.
    pub fn conclude(&mut self, t: u64) -> Result<SliceRecord, FlightError> {
        let began = Instant::now();
        let (mut evidence, changed_at) = self.evidence();
        self.driver.advance(&mut evidence, &self.unobserved_mcdm)?;
        let engine = self.driver.engine();
        let step = engine.last();
        let decision = step.decision();
        let dvar = engine.decision_var();
        let name = |s: u16| dvar.map(|d| self.model.dbn.vars[d].states[s as usize].clone());
        let scenario = decision.and_then(name);
        let placement = step.placement().map(|a| a.name.clone());
        let placement_index = step.choice.placement;
        let fail_safe = step.fail_safe.map(|f| f.to_string());
        let changed = decision != self.last;
        let command = scenario.as_ref().and_then(|id| self.model.scenarios.iter().find(|s| s.id == *id)?.command);
        let mut events = std::mem::take(&mut self.pending_events);
        match command {
            Some(c) if changed && c != Command::Nothing => self.commander.enter(c, &mut events),
            _ => self.commander.tick(&mut events),
        }
        let mut latency = None;
        for e in &events {
            if let Event::Sent { command, attempt } = e {
                self.send_command(*command, *attempt);
                if *attempt == 1 {
                    latency = changed_at.map(|at| at.elapsed().as_micros() as u64);
                }
            }
        }
        self.publish(decision, placement_index, changed.then_some(scenario.as_deref()).flatten(), command);
        self.last = decision;
        self.last_evidence.clone_from(&evidence);
        Ok(SliceRecord {
            t,
            evidence,
            scenario,
            changed,
            placement,
            events,
            fail_safe,
            late_us: 0,
            cost_us: began.elapsed().as_micros() as u64,
            overrun: false,
            command_latency_us: latency,
        })
    }

    /// The slice's evidence, and when the earliest message arrived that changed a
    /// variable's reading from the last slice's.
    fn evidence(&mut self) -> (Vec<Option<u16>>, Option<Instant>) {
        let net = &self.model.dbn;
        let mut evidence = vec![None; net.vars.len()];
        let mut changed_at: Option<Instant> = None;
        for r in self.listener.conclude(&self.model.telemetry) {
            evidence[r.var] = Some(r.state);
            if self.last_evidence[r.var] != Some(r.state)
                && let Some(at) = r.at
            {
                changed_at = Some(changed_at.map_or(at, |c| c.min(at)));
            }
        }
        let mut values: Vec<(usize, Option<f64>)> = Vec::new();
        for &(task, v) in &self.sensors {
            let value = match values.iter().find(|(u, _)| *u == task) {
                Some(&(_, x)) => x,
                None => {
                    let named = self.value_names.iter().find(|(u, _)| *u == task).map(|(_, n)| n.as_str());
                    let x = self.measures.take(task).or_else(|| named.and_then(|n| self.listener.take_value(n)));
                    values.push((task, x));
                    x
                }
            };
            evidence[v] = value.and_then(|m| net.vars[v].state_for(m));
        }
        self.listener.clear_values();
        (evidence, changed_at)
    }

    fn send_command(&self, command: Command, attempt: u32) {
        let Some((id, p)) = command.mavlink() else { return };
        let Some(cmd) = num_traits::FromPrimitive::from_u16(id) else { return };
        let cmd: MavCmd = cmd;
        let (target_system, target_component) = self.listener.autopilot.unwrap_or((1, 1));
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command: cmd,
            target_system,
            target_component,
            confirmation: attempt.saturating_sub(1).min(255) as u8,
        });
        self.link.send(&msg);
    }

    /// The decision as `NAMED_VALUE_INT`s, a `STATUSTEXT` when it changed, and our
    /// HEARTBEAT once a second.
    fn publish(
        &mut self,
        decision: Option<u16>,
        placement: Option<usize>,
        entered: Option<&str>,
        command: Option<Command>,
    ) {
        let ms = self.started.elapsed().as_millis() as u32;
        let value = |name: &str, value: i32| {
            MavMessage::NAMED_VALUE_INT(NAMED_VALUE_INT_DATA { time_boot_ms: ms, value, name: name.into() })
        };
        self.link.send(&value("scenario", decision.map_or(-1, i32::from)));
        self.link.send(&value("placement", placement.map_or(-1, |p| p as i32)));
        if let Some(id) = entered {
            let emergency = self.model.scenarios.iter().any(|s| s.id == id && s.emergency);
            let what = command.map_or(String::new(), |c| format!(" ({})", c.spelling()));
            let text = format!("sortie: scenario {id}{what}");
            let severity = if emergency { MavSeverity::MAV_SEVERITY_CRITICAL } else { MavSeverity::MAV_SEVERITY_INFO };
            let data = STATUSTEXT_DATA { severity, text: text.as_str().into() };
            self.link.send(&MavMessage::STATUSTEXT(data));
        }
        if self.last_heartbeat.is_none_or(|h| h.elapsed() >= Duration::from_secs(1)) {
            self.last_heartbeat = Some(Instant::now());
            self.link.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
                autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            }));
        }
    }
}
