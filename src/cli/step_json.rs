//! A slice's JSON for `run --format json`, serialised straight from the step: borrowed
//! views with `Serialize`, so no value tree is built and no name or number is copied.

use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
use sortie::engine::Engine;
use sortie::model::Network;

/// `{"k": v, ...}` over parallel slices of names and values.
pub struct Pairs<'a, K, V>(pub &'a [K], pub &'a [V]);

impl<K: AsRef<str>, V: Serialize> Serialize for Pairs<'_, K, V> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len().min(self.1.len())))?;
        for (k, v) in self.0.iter().zip(self.1) {
            m.serialize_entry(k.as_ref(), v)?;
        }
        m.end()
    }
}

/// `{"k": v, ...}` over owned pairs, in their order: a placement's `{"task": "hw"}`, an
/// alternative's derived levels.
pub struct Entries<K, V>(pub Vec<(K, V)>);

impl<K: Serialize, V: Serialize> Serialize for Entries<K, V> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// `{"task": "hw", ...}`.
pub type Assignment<'a> = Entries<&'a str, &'static str>;

/// Every variable's filtered marginal, `{"var": {"state": p, ...}, ...}`.
pub struct Marginals<'a>(pub &'a Network, pub &'a Engine);

impl Serialize for Marginals<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.vars.len()))?;
        for (v, var) in self.0.vars.iter().enumerate() {
            m.serialize_entry(&var.name, &Pairs(&var.states, self.1.marginal(v)))?;
        }
        m.end()
    }
}

/// A derived MCDM level of an alternative.
#[derive(Serialize)]
pub struct Level<'a> {
    pub figure: &'static str,
    pub value: f64,
    pub level: &'a str,
}

/// `{"var": {"figure", "value", "level"}, ...}`.
pub type Levels<'a> = Entries<&'a str, Level<'a>>;

/// One placement alternative.
#[derive(Serialize)]
pub struct AlternativeJson<'a> {
    pub placement: Assignment<'a>,
    pub name: &'a str,
    pub eu: Option<f64>,
    pub feasible: bool,
    pub lut: f64,
    pub ff: f64,
    pub dsp: f64,
    pub bram18: f64,
    pub latency_ms: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub derived: Option<Levels<'a>>,
}

/// `"fallback": {"from", "reason"}`.
#[derive(Serialize)]
pub struct Fallback<'a> {
    pub from: &'a str,
    pub reason: &'a str,
}

/// `"waiting": {"scenario", "held", "lead", "margin", "streak", "dwell"}`: the proposal
/// hysteresis or dwell held back.
#[derive(Serialize)]
pub struct Waiting<'a> {
    pub scenario: &'a str,
    pub held: &'a str,
    pub lead: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
    pub streak: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dwell: Option<u32>,
}

/// `"regions": {"held": {REGION: TASK}, "loads": [{"region", "task", "ms"}], "load_ms"}`:
/// what the reconfigurable regions held when the placement was chosen, and what it loads.
#[derive(Serialize)]
pub struct Regions<'a> {
    pub held: Entries<&'a str, &'a str>,
    pub loads: Vec<Load<'a>>,
    pub load_ms: f64,
}

/// One partial bitstream a placement loads.
#[derive(Serialize)]
pub struct Load<'a> {
    pub region: &'a str,
    pub task: &'a str,
    pub ms: f64,
}

/// One slice, in the documented key order.
#[derive(Serialize)]
pub struct StepJson<'a> {
    pub t: u64,
    pub posterior: Pairs<'a, String, f64>,
    pub prediction: Pairs<'a, String, f64>,
    pub ranking: Vec<&'a str>,
    pub argmax: Option<&'a str>,
    pub decision: Option<&'a str>,
    pub placement: Assignment<'a>,
    pub alternatives: Vec<AlternativeJson<'a>>,
    pub p_evidence: f64,
    pub log_likelihood: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rule: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tie_with: Option<Vec<&'a str>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tie_rule: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fail_safe: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallback: Option<Fallback<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waiting: Option<Waiting<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regions: Option<Regions<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub marginals: Option<Marginals<'a>>,
}
