//! Placement feasibility (verification issue, "Kani-compatible harnesses"): a placement
//! that `fit` accepts never exceeds a capacity of the device nor the deadline. This is
//! what `placement_fits` and the engine's choice rely on.

use sortie::model::num::Q;
use sortie::model::placement::{Resource, Site, fit};

/// A mission on a 1000-LUT device with one CPU core and a deadline, whose scenario runs
/// three tasks with the given HW LUTs, HW and SW latencies; `hw[k]` places task k in
/// fabric. The spec text is built here and loaded like any spec.
///
/// Assumptions: figures up to 2^16 (the spec's numbers are exact rationals either way).
pub fn check_fit_never_exceeds_a_capacity(
    lut: [u16; 3],
    hw_ms: [u16; 3],
    sw_ms: [u16; 3],
    hw: [bool; 3],
    deadline: u16,
) {
    let tasks: String = (0..3)
        .map(|k| {
            format!(
                "task t{k} {{\n  sw {{\n    latency {} ms\n  }}\n  hw {{\n    latency {} ms\n    lut {}\n  }}\n}}\n",
                sw_ms[k], hw_ms[k], lut[k]
            )
        })
        .collect();
    let src = format!(
        "mission m {{\n  slice 1 s\n  horizon 1\n}}\nplatform p {{\n  lut 1000\n  ff 1000\n  dsp 10\n  bram18 10\n  cpu_cores 1\n  clock 100 MHz\n  deadline {deadline} ms\n}}\nsignal hm\n{tasks}scenario S0 {{\n  run t0, t1, t2\n  priority 2\n}}\nscenario Su {{\n  run t0\n  priority 1\n  emergency\n}}\nnetwork {{\n  chance h {{ok, bad}}\n  sensor a {{off, on}} reads hm\n  decision scenario {{S0, Su}}\n  h {{ ok 0.5 bad 0.5 }}\n  a | h {{\n    ok: {{off 1}}\n    bad: {{on 1}}\n  }}\n  scenario | h {{\n    ok: {{S0 1}}\n    bad: {{Su 1}}\n  }}\n}}\n"
    );
    let (model, _) = sortie::pipeline::load_model(&src).expect("the harness spec loads");
    let sites: Vec<Site> = hw.iter().map(|&h| if h { Site::Hw } else { Site::Sw }).collect();
    let f = fit(&model, &model.scenarios[0], &sites);
    if f.fits() {
        for r in Resource::ALL {
            assert!(*r.of(&f.fabric) <= Q::from_integer((*r.of(&model.platform.capacity)).into()), "{}", r.name());
        }
        assert!(f.latency_ms <= model.platform.deadline_ms);
    }
    // The fabric use is exactly the HW tasks' LUTs (no decision core declared).
    let used: u64 = (0..3).filter(|&k| hw[k]).map(|k| lut[k] as u64).sum();
    assert_eq!(f.fabric.lut, Q::from_integer(used.into()));
}

#[cfg(kani)]
#[kani::proof]
#[kani::unwind(4)]
fn kani_fit_never_exceeds_a_capacity() {
    check_fit_never_exceeds_a_capacity(kani::any(), kani::any(), kani::any(), kani::any(), kani::any());
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
        #[test]
        fn fit_never_exceeds_a_capacity(
            lut in [0u16..600, 0u16..600, 0u16..600],
            hw_ms in [1u16..100, 1u16..100, 1u16..100],
            sw_ms in [1u16..100, 1u16..100, 1u16..100],
            hw in [any::<bool>(), any::<bool>(), any::<bool>()],
            deadline in 1u16..250,
        ) {
            check_fit_never_exceeds_a_capacity(lut, hw_ms, sw_ms, hw, deadline);
        }
    }
}
