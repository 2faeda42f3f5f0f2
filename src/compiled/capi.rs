//! The C API of the onboard core (feature `capi`), for firmware that links a no_std
//! staticlib and a bundle (a file's bytes, or the array `sortie build --emit-c` writes).
//!
//! The caller owns all memory: `sortie_ram_size` says how many bytes a bundle needs,
//! `sortie_open` validates the bundle once and lays the engine out in the caller's block
//! (the handle is a pointer into it), `sortie_step` filters and decides one slice. Nothing
//! allocates; every entry point checks its pointers and lengths and reports errors as
//! negative return codes, never a panic. The declarations are in the header `--emit-c`
//! writes (`bundle::c`).
//!
//! Safety contract (the C side's): the bundle bytes and the RAM block outlive the handle
//! and are not written while it is in use; one handle is used by one thread at a time.

#![allow(unsafe_code)]

use super::bundle::{Bundle, Names};
use super::decide::Rule;
use super::filter::StepError;
use super::mission::{Mission, State, Storage};
use core::mem::{align_of, size_of};

/// Success.
pub const SORTIE_OK: i32 = 0;
/// The bundle does not validate (`error_offset` says where).
pub const SORTIE_BAD_BUNDLE: i32 = -1;
/// The RAM block is too small (see `sortie_ram_size`).
pub const SORTIE_RAM_TOO_SMALL: i32 = -2;
/// A required pointer is null.
pub const SORTIE_NULL: i32 = -3;
/// Evidence has the wrong length or a state out of range.
pub const SORTIE_BAD_EVIDENCE: i32 = -4;
/// The mission's tables are inconsistent with its storage (cannot happen after `sortie_open`).
pub const SORTIE_INTERNAL: i32 = -5;

/// One slice's decision, as C sees it: -1 for "none" in every index field.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct SortieDecision {
    /// Slice index.
    pub t: u64,
    /// The scenario flown next.
    pub scenario: i32,
    /// Its placement (index among the scenario's alternatives).
    pub placement: i32,
    /// The posterior's argmax.
    pub argmax: i32,
    /// The scenario that had no eligible placement, when `scenario` is its fallback.
    pub fallback_from: i32,
    /// 0: no rule (argmax), 1: failure rule, 2: threshold rule.
    pub rule_kind: i32,
    /// The failure or threshold rule's index (declared order).
    pub rule_index: i32,
    /// 1 when the slice's evidence was impossible and it failed safe.
    pub fail_safe: i32,
    /// The scenario hysteresis or dwell held back (the held one is `scenario`), or -1.
    pub waiting: i32,
    /// P(e_t | e_0..t-1).
    pub p_evidence: f64,
    /// ln P(e_0..t).
    pub log_likelihood: f64,
    /// The time the placement spends loading partial bitstreams into regions (ms).
    pub load_ms: f64,
    /// What the regions held when it was chosen (the configuration number; 0 without regions).
    pub config: i32,
    /// Zero (keeps the struct a multiple of 8 bytes).
    pub reserved: i32,
}

/// The engine as it lives at the start of the caller's RAM block.
pub struct Handle {
    mission: Mission<'static, f64>,
    names: Names<'static>,
    storage: Storage<'static, f64>,
    evidence: &'static mut [Option<u16>],
    mcdm_evidence: &'static mut [Option<u16>],
    state: State,
}

/// Bytes of the layout: the handle, then each buffer at its alignment.
struct Layout {
    f64s: usize,
    u16s: usize,
    options: usize,
}

fn layout(mission: &Mission<'_, f64>) -> Layout {
    let ram = mission.ram();
    let n_mcdm = mission.scenarios.and_then(|s| s.placement).map_or(0, |p| p.n_mcdm_vars as usize);
    Layout {
        f64s: 2 * ram.nodes + 2 * ram.indicators + ram.belief + ram.states,
        u16s: ram.states,
        options: 2 * ram.vars + n_mcdm,
    }
}

impl Layout {
    fn bytes(&self) -> usize {
        // Worst-case alignment padding before the handle and between the blocks.
        size_of::<Handle>()
            + align_of::<Handle>()
            + self.f64s * 8
            + 8
            + self.u16s * 2
            + 2
            + self.options * size_of::<Option<u16>>()
            + align_of::<Option<u16>>()
    }
}

/// # Safety
/// `ptr..ptr+len` must be a readable region (or `ptr` null).
unsafe fn bundle_bytes<'a>(ptr: *const u8, len: usize) -> Option<&'a [u8]> {
    if ptr.is_null() {
        return None;
    }
    // SAFETY: the caller promises `len` readable bytes at `ptr`.
    Some(unsafe { core::slice::from_raw_parts(ptr, len) })
}

/// Bytes of RAM `sortie_open` needs for this bundle, or 0 when it does not validate.
///
/// # Safety
/// `bundle` points to `len` readable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_ram_size(bundle: *const u8, len: usize) -> usize {
    // SAFETY: forwarded contract.
    let Some(bytes) = (unsafe { bundle_bytes(bundle, len) }) else { return 0 };
    match Bundle::<f64>::from_bytes(bytes) {
        Ok(b) => layout(&b.mission()).bytes(),
        Err(_) => 0,
    }
}

/// A bump allocator over the caller's block.
struct Carver {
    at: *mut u8,
    end: *mut u8,
}

impl Carver {
    /// `n` values of `X` set to `init`, aligned; `None` when the block is exhausted.
    ///
    /// # Safety
    /// `at..end` is writable memory owned by the caller for `'static` (the handle's life).
    unsafe fn take<X: Copy>(&mut self, n: usize, init: X) -> Option<&'static mut [X]> {
        let pad = self.at.align_offset(align_of::<X>());
        let bytes = n.checked_mul(size_of::<X>())?;
        let room = (self.end as usize).checked_sub(self.at as usize)?;
        if pad.checked_add(bytes)? > room {
            return None;
        }
        // SAFETY: `pad + bytes` fits in the block, the pointer is aligned for X, and every
        // element is written before the slice is made.
        unsafe {
            let p = self.at.add(pad) as *mut X;
            for k in 0..n {
                p.add(k).write(init);
            }
            self.at = self.at.add(pad + bytes);
            Some(core::slice::from_raw_parts_mut(p, n))
        }
    }
}

/// Validates the bundle and lays an engine out in `ram`; `*out` receives the handle.
/// Returns `SORTIE_OK`, or `SORTIE_BAD_BUNDLE` with the byte offset in `*error_offset`
/// (if not null), `SORTIE_RAM_TOO_SMALL` or `SORTIE_NULL`.
///
/// # Safety
/// `bundle` points to `len` readable bytes and `ram` to `ram_len` writable bytes, both
/// outliving the handle; `out` and `error_offset` are valid for writes (or null).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_open(
    bundle: *const u8,
    len: usize,
    ram: *mut u8,
    ram_len: usize,
    out: *mut *mut Handle,
    error_offset: *mut usize,
) -> i32 {
    if out.is_null() || ram.is_null() {
        return SORTIE_NULL;
    }
    // SAFETY: forwarded contract; the bytes outlive the handle.
    let Some(bytes) = (unsafe { bundle_bytes(bundle, len) }) else { return SORTIE_NULL };
    let b = match Bundle::<f64>::from_bytes(bytes) {
        Ok(b) => b,
        Err(e) => {
            if !error_offset.is_null() {
                // SAFETY: checked non-null; the caller promises it is writable.
                unsafe { error_offset.write(e.offset) };
            }
            return SORTIE_BAD_BUNDLE;
        }
    };
    let mission = b.mission();
    let l = layout(&mission);
    if ram_len < l.bytes() {
        return SORTIE_RAM_TOO_SMALL;
    }
    // SAFETY: `ram..ram+ram_len` is the caller's writable block for the handle's life.
    let mut c = Carver { at: ram, end: unsafe { ram.add(ram_len) } };
    let handle_at = c.at.align_offset(align_of::<Handle>());
    // SAFETY: the handle is placed first at its alignment; `l.bytes()` reserves its size.
    let handle = unsafe { c.at.add(handle_at) as *mut Handle };
    c.at = unsafe { c.at.add(handle_at + size_of::<Handle>()) };
    let ram_counts = mission.ram();
    let n_mcdm = mission.scenarios.and_then(|s| s.placement).map_or(0, |p| p.n_mcdm_vars as usize);
    // SAFETY: each carve stays inside the block (checked against `end`).
    let parts = unsafe {
        (|| {
            Some((
                Storage {
                    values: c.take(ram_counts.nodes, 0.0)?,
                    adjoint: c.take(ram_counts.nodes, 0.0)?,
                    indicators: c.take(ram_counts.indicators, 1.0)?,
                    belief: c.take(ram_counts.belief, 0.0)?,
                    marginals: c.take(ram_counts.indicators, 0.0)?,
                    prediction: c.take(ram_counts.states, 0.0)?,
                    ranking: c.take(ram_counts.states, 0u16)?,
                    kept: c.take(ram_counts.vars, None)?,
                },
                c.take(ram_counts.vars, None)?,
                c.take(n_mcdm, None)?,
            ))
        })()
    };
    let Some((storage, evidence, mcdm_evidence)) = parts else { return SORTIE_RAM_TOO_SMALL };
    // SAFETY: the bundle outlives the handle (the caller's contract), so its views may be
    // treated as 'static for the handle's life.
    let mission: Mission<'static, f64> =
        unsafe { core::mem::transmute::<Mission<'_, f64>, Mission<'static, f64>>(mission) };
    let names: Names<'static> = unsafe { core::mem::transmute::<Names<'_>, Names<'static>>(b.names()) };
    // SAFETY: `handle` is aligned and inside the block; `out` is writable.
    unsafe {
        handle.write(Handle { mission, names, storage, evidence, mcdm_evidence, state: State::default() });
        out.write(handle);
    }
    SORTIE_OK
}

fn index(x: Option<impl Into<u64>>) -> i32 {
    x.map_or(-1, |v| i32::try_from(v.into()).unwrap_or(-1))
}

/// Copies C evidence (-1 = unobserved, else a state) into `slots`.
fn read_evidence(src: &[i32], slots: &mut [Option<u16>]) -> bool {
    if src.len() != slots.len() {
        return false;
    }
    for (slot, &x) in slots.iter_mut().zip(src) {
        *slot = match x {
            -1 => None,
            s => match u16::try_from(s) {
                Ok(s) => Some(s),
                Err(_) => return false,
            },
        };
    }
    true
}

/// Filters and decides one slice. `evidence` has one entry per DBN variable and
/// `mcdm_evidence` one per MCDM variable (`m` may be 0 to leave every external unobserved),
/// each -1 for unobserved or the state's index.
///
/// # Safety
/// `engine` came from `sortie_open`; the arrays hold `n` and `m` readable entries (or are
/// null with length 0); `out` is writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_step(
    engine: *mut Handle,
    evidence: *const i32,
    n: usize,
    mcdm_evidence: *const i32,
    m: usize,
    out: *mut SortieDecision,
) -> i32 {
    if engine.is_null() || out.is_null() || (evidence.is_null() && n > 0) || (mcdm_evidence.is_null() && m > 0) {
        return SORTIE_NULL;
    }
    // SAFETY: the caller's contract: a live handle used by one thread, readable arrays.
    let (h, ev, mcdm) = unsafe {
        let ev: &[i32] = if n == 0 { &[] } else { core::slice::from_raw_parts(evidence, n) };
        let mcdm: &[i32] = if m == 0 { &[] } else { core::slice::from_raw_parts(mcdm_evidence, m) };
        (&mut *engine, ev, mcdm)
    };
    if !read_evidence(ev, h.evidence) {
        return SORTIE_BAD_EVIDENCE;
    }
    if m == 0 {
        h.mcdm_evidence.iter_mut().for_each(|x| *x = None);
    } else if !read_evidence(mcdm, h.mcdm_evidence) {
        return SORTIE_BAD_EVIDENCE;
    }
    let d = match h.mission.step(&mut h.storage, &mut h.state, h.evidence, h.mcdm_evidence) {
        Ok(d) => d,
        Err(StepError::EvidenceLength | StepError::NoSuchState { .. }) => return SORTIE_BAD_EVIDENCE,
        Err(_) => return SORTIE_INTERNAL,
    };
    let (rule_kind, rule_index) = match d.choice.rule {
        None => (0, -1),
        Some(Rule::Failure(k)) => (1, index(Some(k as u64))),
        Some(Rule::Threshold(k)) => (2, index(Some(k as u64))),
    };
    let decision = SortieDecision {
        t: d.t,
        scenario: index(d.choice.scenario),
        placement: index(d.choice.placement.map(|k| k as u64)),
        argmax: index(d.argmax),
        fallback_from: index(d.choice.fallback_from),
        rule_kind,
        rule_index,
        fail_safe: i32::from(d.fail_safe),
        waiting: index(d.choice.waiting),
        p_evidence: d.p_evidence,
        log_likelihood: d.log_likelihood,
        load_ms: d.load_ms,
        config: i32::try_from(d.config).unwrap_or(-1),
        reserved: 0,
    };
    // SAFETY: checked non-null; the caller promises it is writable.
    unsafe { out.write(decision) };
    SORTIE_OK
}

/// The decision variable's posterior after the last step; `*n` receives its length.
///
/// # Safety
/// `engine` came from `sortie_open`; `n` is writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_posterior(engine: *const Handle, n: *mut usize) -> *const f64 {
    if engine.is_null() || n.is_null() {
        return core::ptr::null();
    }
    // SAFETY: a live handle; `n` writable.
    unsafe {
        let h = &*engine;
        let post = h.mission.posterior(h.storage.marginals);
        n.write(post.len());
        post.as_ptr()
    }
}

/// The one-step prediction of the decision variable after the last step.
///
/// # Safety
/// As `sortie_posterior`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_prediction(engine: *const Handle, n: *mut usize) -> *const f64 {
    if engine.is_null() || n.is_null() {
        return core::ptr::null();
    }
    // SAFETY: a live handle; `n` writable.
    unsafe {
        let h = &*engine;
        let states = h.mission.ram().states;
        let pred = h.storage.prediction.get(..states).unwrap_or(&[]);
        n.write(pred.len());
        pred.as_ptr()
    }
}

/// Counts: 0 DBN variables, 1 scenarios, 2 the decision variable (-1 none), 3 MCDM variables.
///
/// # Safety
/// `engine` came from `sortie_open`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_count(engine: *const Handle, what: i32) -> i64 {
    if engine.is_null() {
        return -1;
    }
    // SAFETY: a live handle.
    let h = unsafe { &*engine };
    let ram = h.mission.ram();
    match what {
        0 => ram.vars as i64,
        1 => ram.states as i64,
        2 => h.mission.scenarios.map_or(-1, |s| i64::from(s.var)),
        3 => h.mcdm_evidence.len() as i64,
        _ => -1,
    }
}

/// Name `k` of the string table (see `compiled::bundle`): `*len` receives its length in
/// bytes (not NUL-terminated). Null when out of range.
///
/// # Safety
/// `engine` came from `sortie_open`; `len` is writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_name(engine: *const Handle, k: usize, len: *mut usize) -> *const u8 {
    if engine.is_null() || len.is_null() {
        return core::ptr::null();
    }
    // SAFETY: a live handle; `len` writable.
    unsafe {
        let h = &*engine;
        if k >= h.names.len() {
            return core::ptr::null();
        }
        let s = h.names.get(k);
        len.write(s.len());
        s.as_ptr()
    }
}

/// The string-table index of state `s` of DBN variable `v` (-1 when out of range).
///
/// # Safety
/// `engine` came from `sortie_open`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_state_name_index(engine: *const Handle, v: usize, s: usize) -> i64 {
    if engine.is_null() {
        return -1;
    }
    // SAFETY: a live handle.
    let h = unsafe { &*engine };
    let t = &h.mission.transition;
    match t.indicators_of(v) {
        Some((off, card)) if s < card => (t.indicator_offset.len() + off + s) as i64,
        _ => -1,
    }
}

/// The string-table index of alternative `k` of scenario `s` (-1 when out of range).
///
/// # Safety
/// `engine` came from `sortie_open`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn sortie_alternative_name_index(engine: *const Handle, s: usize, k: usize) -> i64 {
    if engine.is_null() {
        return -1;
    }
    // SAFETY: a live handle.
    let h = unsafe { &*engine };
    let Some(p) = h.mission.scenarios.and_then(|sc| sc.placement) else { return -1 };
    let Ok(s16) = u16::try_from(s) else { return -1 };
    if k >= p.n_alternatives(s16) {
        return -1;
    }
    let t = &h.mission.transition;
    (t.indicator_offset.len() + t.n_indicators() + p.alt_base[s] as usize + k) as i64
}
