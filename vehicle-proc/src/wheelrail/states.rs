//! The three wheel–rail states of the reference study's scenarios (EN 15302 equivalent conicity
//! 0.04, 0.10 and 0.70 at 3 mm), shipped as profile files in `vehicle-proc/data/` and embedded in
//! the binary.
//!
//! All come from the Manchester-benchmark S1002 (`orchestrator/examples/design_wheel_states.rs`):
//! low keeps the S1002 flange and flange root and replaces the tread, beyond the point where the
//! S1002 slope equals the taper t = 0.03813 (a C¹ joint), by a cone. Normal is the S1002 itself, a
//! real profile pair (until then a cone tread of taper 0.09125, λe 0.0998 at every
//! amplitude), on the same rail at its own wheelset parameters: gauge 1439 mm, flange back
//! 1360 mm ([`WheelRailState::wheelset_params`]).
//! High is a hollow-worn S1002 (ASSUMED construction): a wear band is removed from
//! the radius, 0 outside −48 mm < y < +58 mm (wheel-profile y, toward the field side), rising
//! as a half cosine from the flange flank to 4 mm at y = +12.5 mm (the running band at this
//! flange back) and falling as a half cosine to the outer tread — a tread hollow with
//! flange-root wear, its four numbers chosen so that the conicity stays in 0.60–0.80 over
//! 1–4 mm (not a measured profile). It replaces an S1002 with its flange moved 6 mm toward the
//! tread, whose conicity had a flange step (0.64 at 2 mm, 1.63 at 4 mm).
//! On the (already canted) 1:40 UIC60 rail, r0 = 0.625 m, low and high at gauge 1435 mm and
//! flange back 1353 mm ([`WheelsetParams::default`]), their EN 15302 conicities at 1/2/3/4/5 mm
//! are low 0.0400/0.0400/0.0400/0.0662/0.0779, normal 0.0261/0.0311/0.1034/0.1068/0.1051 (the new
//! S1002's contact jump between 2 and 3 mm), high 0.767/0.690/0.718/0.645/0.569 (tests
//! `shipped_states_have_their_conicity`, `high_state_rises_without_a_step`; table in
//! `docs/validation.md`). The high state's Δr has
//! a contact jump across the hollow at y = 2.6 mm (Δr 3.15 → 4.32 mm within one 0.05 mm table
//! step, the other wheel's contact moving to the field-side shoulder) and the S1002 flange
//! contact at y ≈ 8.4 mm; it holds only for these wheelset parameters (gauge, flange back).

use super::contact::{ContactTable, WheelsetParams};
use super::profile::Profile;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// A wheel–rail state by its equivalent conicity at 3 mm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum WheelRailState {
    /// λe(3 mm) = 0.04.
    Low,
    /// λe(3 mm) = 0.10 ("standard profiles").
    Normal,
    /// λe(3 mm) ≈ 0.70: a hollow-worn wheel, λe within 0.60–0.80 over 1–4 mm (0.718 at 3 mm).
    High,
}

impl WheelRailState {
    pub const ALL: [WheelRailState; 3] = [
        WheelRailState::Low,
        WheelRailState::Normal,
        WheelRailState::High,
    ];

    /// The design conicity at 3 mm.
    pub fn target_conicity(self) -> f64 {
        match self {
            WheelRailState::Low => 0.04,
            WheelRailState::Normal => 0.10,
            WheelRailState::High => 0.70,
        }
    }

    /// The wheelset and track parameters the state's conicity holds for. Low and high: gauge
    /// 1435 mm, flange back 1353 mm ([`WheelsetParams::default`]), the design parameters of their
    /// constructed profiles. Normal: a real pair, the new Manchester-benchmark S1002 on
    /// the 1:40 UIC60 at the S1002 wheelset's standard back-to-back of 1360 mm on track of gauge
    /// 1439 mm (4 mm wide, within the gauge of track in service): EN 15302 conicity 0.026 /
    /// 0.031 / 0.103 / 0.107 / 0.105 at 1–5 mm (the S1002's contact jump between 2 and 3 mm).
    pub fn wheelset_params(self) -> WheelsetParams {
        match self {
            WheelRailState::Low | WheelRailState::High => WheelsetParams::default(),
            WheelRailState::Normal => WheelsetParams {
                track_gauge_m: 1.439,
                flange_back_m: 1.360,
                ..WheelsetParams::default()
            },
        }
    }

    /// File name of the shipped wheel profile in `vehicle-proc/data/`.
    pub fn file_name(self) -> &'static str {
        match self {
            WheelRailState::Low => "wheel_low_0p04.prw",
            WheelRailState::Normal => "wheel_normal_0p10.prw",
            WheelRailState::High => "wheel_high_0p70.prw",
        }
    }

    fn text(self) -> &'static str {
        match self {
            WheelRailState::Low => include_str!("../../data/wheel_low_0p04.prw"),
            WheelRailState::Normal => include_str!("../../data/wheel_normal_0p10.prw"),
            WheelRailState::High => include_str!("../../data/wheel_high_0p70.prw"),
        }
    }
}

impl std::str::FromStr for WheelRailState {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "low" => Ok(Self::Low),
            "normal" | "standard" => Ok(Self::Normal),
            "high" => Ok(Self::High),
            _ => Err(format!(
                "unknown wheel–rail state `{s}` (expected low, normal or high)"
            )),
        }
    }
}

const S1002: &str = include_str!("../../data/MBench_S1002_v3.prw");
const UIC60: &str = include_str!("../../data/MBench_UIC60_v3.prr");

// The embedded files are fixed and covered by tests; parsing them cannot fail at run time.
#[allow(clippy::expect_used)]
fn parse(name: &str, text: &str) -> Profile {
    Profile::parse_simpack(name, text).expect("embedded profile parses (tested)")
}

/// The shipped wheel profile of a state.
pub fn wheel_profile(state: WheelRailState) -> Profile {
    parse(state.file_name(), state.text())
}

/// The plain S1002 wheel (Manchester benchmark).
pub fn s1002() -> Profile {
    parse("MBench_S1002_v3.prw", S1002)
}

/// The UIC60 rail, already canted 1:40 (Manchester benchmark).
pub fn uic60() -> Profile {
    parse("MBench_UIC60_v3.prr", UIC60)
}

/// Contact table of a state with its wheelset parameters ([`WheelRailState::wheelset_params`];
/// built once, then cloned).
#[allow(clippy::expect_used)]
pub fn contact_table(state: WheelRailState) -> ContactTable {
    static CACHE: [OnceLock<ContactTable>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    let i = WheelRailState::ALL
        .iter()
        .position(|&s| s == state)
        .unwrap_or(0);
    CACHE[i]
        .get_or_init(|| {
            ContactTable::build(&wheel_profile(state), &uic60(), &state.wheelset_params())
                .expect("shipped profiles build a table (tested)")
        })
        .clone()
}

/// Contact table of a state with other wheelset parameters (the design conicity then no
/// longer holds exactly).
pub fn contact_table_with(
    state: WheelRailState,
    params: &WheelsetParams,
) -> Result<ContactTable, super::contact::ContactError> {
    ContactTable::build(&wheel_profile(state), &uic60(), params)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wheelrail::conicity::equivalent_conicity;

    /// The reference study's wheel–rail states: the shipped wheel profiles on the 1:40 UIC60 rail
    /// (gauge 1435 mm, flange back 1353 mm, r0 = 0.625 m) have EN 15302 conicity 0.04 and 0.10 at
    /// 3 mm (low, normal: within ±0.01) and, for the high state (a hollow-worn wheel), within
    /// 0.60–0.80 at every amplitude 1, 2, 3 and 4 mm; the shipped Δr CSV agrees with the recomputed
    /// table.
    #[test]
    fn shipped_states_have_their_conicity() {
        for s in WheelRailState::ALL {
            let t = contact_table(s);
            let c = equivalent_conicity(&t.delta_r(), 0.003).unwrap();
            println!("{s:?}: EN 15302 conicity at 3 mm = {c:.4}");
            if s == WheelRailState::High {
                for a_mm in [1.0, 2.0, 3.0, 4.0] {
                    let c = equivalent_conicity(&t.delta_r(), a_mm * 1e-3).unwrap();
                    println!("High: EN 15302 conicity at {a_mm} mm = {c:.4}");
                    assert!((0.60..=0.80).contains(&c), "High at {a_mm} mm: {c}");
                }
            } else {
                assert!((c - s.target_conicity()).abs() <= 0.01, "{s:?}: {c}");
            }
            let csv = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("data")
                .join(s.file_name().replace(".prw", "_contact.csv"));
            let text = std::fs::read_to_string(csv).unwrap();
            let d = crate::wheelrail::conicity::DeltaR::parse_csv("shipped", &text).unwrap();
            for (y, v) in d.y_m.iter().zip(&d.delta_r_m).step_by(7) {
                use crate::wheelrail::ContactGeometry;
                assert!((t.eval(*y).delta_r_m() - v).abs() < 2e-6);
            }
        }
    }

    /// The high state has no flange step (the former state went 0.64 → 0.70 → 1.63
    /// at 2, 3, 4 mm): over the EN 15302 amplitudes 0.5 … 8.0 mm in 0.5 mm steps (the orbits
    /// stay inside the flangeway clearance of about 8.4 mm, where the S1002 flange takes the
    /// contact) neighbouring conicities differ by at most 0.10, and Δr(y) never decreases for
    /// 0 ≤ y ≤ 12 mm (a rise into flange contact, no reversal). The bound 0.10 is this test's
    /// statement of "smooth", one seventh of the design conicity; the measured largest step is
    /// printed.
    #[test]
    fn high_state_rises_without_a_step() {
        let t = contact_table(WheelRailState::High);
        let dr = t.delta_r();
        let c: Vec<f64> = (1..=16)
            .map(|i| equivalent_conicity(&dr, i as f64 * 5e-4).unwrap())
            .collect();
        let steps: Vec<f64> = c.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        let worst = steps.iter().cloned().fold(0.0, f64::max);
        println!("High: λe(0.5 … 8.0 mm) = {c:.3?}, largest 0.5-mm step {worst:.3}");
        assert!(worst <= 0.10, "step {worst} in {c:?}");
        for (w, y) in dr.delta_r_m.windows(2).zip(&dr.y_m) {
            if *y >= 0.0 {
                assert!(w[1] >= w[0] - 1e-9, "Δr decreases at y = {} mm", y * 1e3);
            }
        }
    }

    /// Plain S1002 on the 1:40 UIC60 rail, gauge 1435 mm: EN 15302 conicity at 3 mm with the
    /// ASSUMED flange back typical of 200 km/h Bo'-Bo' locomotives (1353 mm) and the Manchester
    /// benchmark's (1360 mm, r0 = 460 mm). Reported; only a plausibility bound is asserted at
    /// 1360 mm (0.15–0.25, the order of values usually quoted for new S1002 on 1:40 UIC60, not a
    /// verified reference). At 1353 mm the centred contact sits on the flatter field side of the
    /// tread.
    #[test]
    fn plain_s1002_conicity() {
        for (fb, r0) in [(1.353, 0.625), (1.360, 0.46), (1.360, 0.625)] {
            let p = WheelsetParams {
                flange_back_m: fb,
                nominal_radius_m: r0,
                ..WheelsetParams::default()
            };
            let t = ContactTable::build(&s1002(), &uic60(), &p).unwrap();
            let c = equivalent_conicity(&t.delta_r(), 0.003).unwrap();
            println!(
                "S1002/UIC60 1:40, gauge 1435, flange back {} mm, r0 {} mm: conicity(3 mm) = {c:.4}",
                fb * 1e3,
                r0 * 1e3
            );
            if fb > 1.355 {
                assert!(c > 0.15 && c < 0.25, "{c}");
            }
        }
        assert_eq!(
            "high".parse::<WheelRailState>().unwrap(),
            WheelRailState::High
        );
        assert!("x".parse::<WheelRailState>().is_err());
    }
}
