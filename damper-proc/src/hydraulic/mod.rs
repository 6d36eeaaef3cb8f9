//! The physical-parameter hydraulic yaw damper of the reference study: a double-cycle damper
//! (`hydraulic`) and the same damper with two frequency-selective (FSD) valves (`fsd`).
//!
//! Everything here is a pure model: [`HydraulicDamper`] implements [`crate::Damper`] and is
//! configured by [`HydraulicParams`] (SI units, every value's origin in its doc comment). The
//! bench analysis is in [`crate::bench`].
//!
//! # Topology
//! ```text
//!   rod ──┬──────────────── rebound chamber r (annulus A_a = A_p − A_r) ────────────┐
//!         │  head: piloted check valve r→res (open only when p_c > p_r)              │
//!         │  piston: bleed Ø0.45 │ 3 rebound stages r→c │ 3 compression stages c→r  │
//!         │          FSD valve (rebound)  r→c bypass │ FSD valve (compression) c→r  │
//!         └──────────────── compression chamber c (full piston A_p) ────────────────┤
//!            bottom: foot check valve res→c (refill) only                            │
//!                      reservoir res (oil + gas cushion)                             │
//!   end joints (k_j) in series with the oil column ─────────────────────────────────┘
//! ```
//! All damping valves are on the piston and the bottom has only the refill check valve (the
//! reference's Fig. 6). Rebound (extension): oil goes r → c through the rebound
//! stages, the bleed and (once open) the rebound FSD bypass; the rod volume is refilled from
//! the reservoir through the foot check valve. Compression: the whole swept flow `A_p v` goes
//! c → r through the compression stages, the bleed and the compression FSD bypass, and the rod
//! volume leaves r for the reservoir through the head valve, a check valve piloted by the
//! piston pressure difference (shut in rebound, open in compression; continuity needs such an
//! outlet once the bottom holds no valve — an ordinary check valve r → res would open in
//! rebound too). The rebound chamber stays at reservoir pressure in compression, so an open
//! compression FSD valve relieves the whole compression force. The former model's bottom
//! valve (the compression stack × A_r/A_a, c → res) could not be relieved by the FSD bypass:
//! with the valve open it still carried the rod flow at the full stack pressure, 7.5 kN in
//! compression against 4.2 kN in rebound at 0.637 Hz.
//!
//! # Equations
//! Force, tension positive, absolute pressures, atmosphere `p_a` on the rod end:
//! `F = p_r A_a − p_c A_p + p_a A_r`. Joints: `F = k_j (x − x_p)`, so the piston stroke is
//! `x_p = x − F/k_j` (reported as `piston_stroke_m`). Chamber volumes:
//! `V_r = V_r0 − A_a x_p + A1_r z_r − A1_c z_c`, `V_c = V_c0 + A_p x_p − A1_r z_r + A1_c z_c`
//! (`V_·0` = chamber length at mid-stroke, `(L_tube − L_piston)/2`, times its area, plus the
//! dead volume; `A1 z` is the oil an auxiliary piston moves from its driving chamber to the
//! other).
//!
//! Oil with entrained air, per unit liquid mass (an estimate to start from, not a measured value),
//! with `x0` at `p0` = 1 atm: `v(p) = e^{−(p−p0)/β_l}/ρ0 + x0/(1−x0)/ρ0 · (p0/p)^{1/n}`, hence
//! `1/β_e = x/(n p) + (1−x)/β_l` (0.13 GPa at 1 bar, 1 GPa at 5 bar, 1.7 GPa at 50 bar). Below the
//! cavitation floor `p_v` a vapour cavity opens (`v` continues 1000× steeper), which pins the
//! pressure at `p_v`. Chamber mass `m = V/v(p)`. Reservoir: gas cushion `p V_g^n = const` (`V_g0`
//! at `p_res0`), its oil `m_res = (V_tot − V_g)/v(p_res)`.
//!
//! Orifices and valve openings (as hydraulic 1-D tools model them): `Q = Cq A u sign Δp`,
//! `u = √(2|Δp|/ρ)`, `Cq = Cq_max tanh(2λ/λ_crit)`, `λ = d_h u/ν` — laminar
//! `Q = 4 Cq_max d_h A Δp/(μ λ_crit)` for small λ, turbulent `Q = Cq_max A u` for large λ.
//!
//! Valve stage: static lift `y_s = (Δp A_seat − F_pre)/k` from `Δp = F_pre/A_seat` up to
//! `y_max`, then against its stop: rigid (held at `y_max`) or elastic
//! (`y_max + (Δp A_seat − F_pre − k y_max)/(k + k_stop)`, the blended stages, see
//! [`params::default_rebound_valves`]); opening dynamics `τ ẏ = y_s − y`, curtain area `P y`,
//! `d_h = 2y`. Foot and refill check valves: fixed area beyond a cracking pressure. Head
//! valve: area `A_h S((p_c − p_r)/p_pilot)` (smoothstep S), orifice law on `p_r − p_res`.
//! FSD constant orifice: the short-orifice law of Lichtarowicz et al. (1965) with the bore
//! length ([`fluid::ShortOrificeLaw`]), `1/Cd = 1/Cd_u + 20(1 + 2.25 L/d)/Re`,
//! `Cd_u = 0.827 − 0.0085 L/d` (0.48–0.6 at the 5–25 bar the second chamber sees, 0.78 at the
//! turbulent limit), in parallel with the laminar clearance gap of the d_c2 land
//! `Q = π d_c2 c³ P/(12 μ L_land)`.
//!
//! FSD valve (one per direction, independent parameters). Drive `Δp_d` = driving chamber minus the
//! other (rebound valve: `p_r − p_c`; compression valve: `p_c − p_r`). Auxiliary piston faces:
//! `A1 = π d_c1²/4` in the first chamber (driving pressure), the second chamber swept by the step
//! `A_2 = π(d_c2² − d_c1²)/4` (as in the rough fill-time estimate), the rest vented to the other
//! working chamber through the spring chamber. With the mass dropped (below) the force balance
//! gives the second-chamber pressure above the other chamber: `P = (Δp_d A1 − F_pre − K_d z)/A_2`,
//! and `A_2 ż = Q_o(P) − Q_check(−P)`: outflow through the constant orifice d_c3 while `P > 0`
//! (slow: this is the delay), inflow through orifice and refill check valve when the spring wins
//! (fast reset at stroke reversal). End stops `0 ≤ z ≤ z_max`. **Assumed port geometry:** the step
//! land of the auxiliary piston uncovers an annular groove in the d_c2 bore once `z > h_c`: a
//! rectangular port of width `π d_c2` = 62.8 mm (the default `port_width_m`) and height 1.5 mm,
//! area `π d_c2 · clamp(z − h_c, 0, 1.5 mm)`, `d_h = 2 w s/(w + s)`, connecting the rebound and
//! compression chambers in parallel with the piston valves.
//!
//! **Auxiliary-piston mass dropped** (allowed where justified; its effect was checked:
//! none measurable, for the reasons below, so it stays a checked simplification;
//! friction of the piston is not modelled, ASSUMED negligible against the 60 N preload for a
//! clearance fit without seal): the 30 g mass with
//! K_d makes a 225 Hz mode and with the trapped oil a ≈ 10 kHz one, far above bench frequencies;
//! along the model's own motion the inertia force `m_c z̈` stays below 0.02 N (0.03 % of the
//! preload) while the piston opens, the phase that sets the DVR; during the snap-back at
//! reversal it would be ≈ 6 N, which only changes how fast an already closing valve closes
//! (test `auxiliary_piston_inertia_is_negligible_while_opening`). `mass_kg` is kept in the
//! parameters for that check. The second chamber's oil is taken as incompressible (its
//! compression at 30 bar is < 0.1 % of the swept volume).
//!
//! # Integrator
//! Unknowns at the end of a sub-step: `(p_r, p_c, p_res, z_r, z_c)`. Mass balances
//! `m_k(p, x_p(p), z) = hist_k + β h ṁ_k(p, z)` for the three chambers and
//! `z = hist_z + β h ż(p, z)`, with variable-step BDF2 (`hist`, `β` from the step ratio;
//! backward Euler on the first step) — A-stable and stiffly decaying, so no coupling step can
//! make it blow up. Valve lifts are eliminated: their BDF2 update is an explicit function of
//! the new Δp. Solved by Newton with the analytic 5×5 Jacobian (nalgebra LU), damped after 8
//! iterations (kinks of the valve laws), end stops as an active set. Chamber masses are updated
//! from the flows leaving one chamber and entering another, so the oil mass is conserved to
//! rounding over any number of cycles; the pressures match the masses through `v(p)` to the
//! Newton tolerance (test `oil_mass_is_conserved_over_each_cycle`).
//!
//! Sub-steps are adaptive: at most `max_substep_s` (1 ms), shrunk when the local error
//! estimate (distance between the linear predictor and the corrector / 3) exceeds
//! `error_tolerance_pa` (0.5 bar) on a pressure or `error_tolerance_m` (10 µm) on an auxiliary
//! travel, grown by ≤ 2× per sub-step. Measured at a 1 ms coupling step: 1.01 sub-steps per ms
//! at 25 mm / 0.637 Hz, 1.06 at 25 mm / 1.911 Hz, 1.36 at 2 mm / 10 Hz, 2.0–2.5 Newton
//! iterations per sub-step, no Newton failure. A fixed-step study (test aid
//! `print_substep_study`) showed BDF2 results at 0.5 ms sub-steps within 0.1 % of 0.05 ms ones
//! except at 0.5 mm / 15 Hz (1–2 % at 1 ms): the error control refines exactly there. Coupling
//! steps 0.1 ms and 1 ms agree within 1 % on peak forces, first-harmonic damping and energy,
//! DVR within 1 point (tests `same_result_for_coupling_steps_0_1_and_1_ms`,
//! `integrator_is_stable_for_coupling_steps_0_05_to_1_ms` for 0.05, 0.13, 0.37, 0.7, 1 ms).
//! Cost (criterion, `cargo bench -p benches --bench fsd`, the default `fsd` damper with
//! heating on, i.e. the oil properties re-evaluated every coupling step): one simulated second
//! at a 1 ms coupling step in 2.24 ms at 25 mm / 0.637 Hz (≈ 450× real time) and 2.81 ms at
//! 2 mm / 10 Hz (≈ 360×), measured with `-- --measurement-time 4 --warm-up-time 1` on the
//! shared 2-core machine at load average 13–16 (three helpers and the lead building); the
//! former model measured 1.21 / 1.90 ms on the idle machine.
//!
//! # Parameters the reference study does not give, and why
//! | parameter | value | reason |
//! | --- | --- | --- |
//! | rebound seat areas | 60 mm² each | an estimate to start from (not a measured value): 300 N opening at ≈ 51 bar across the annulus; stages open at 10/30/50 bar |
//! | compression seat areas | × A_p/A_a (73.5 mm²) | same force across the full piston: symmetric damper (derived) |
//! | rebound stage perimeters, stops, stop stiffnesses | 1.0 / 20.6 / 37.1 mm; 0.092 / 0.001 / 1.03 mm; 0.30 / 5.3 MN/m / rigid | **calibrated**: smooth curve 9.6 kN at 0.01 m/s → knee ≈ 16 kN → ≈ 20 kN at 0.3 m/s (no staircase) |
//! | compression perimeters | × (A_p/A_a)² stages 1–2, × (A_p/A_a)^1.5 stage 3 | the stack carries A_p v at Δp·A_a/A_p: laminar / turbulent curtains (derived) |
//! | valve opening time constant | 1 ms | squeeze-film damped disc valves of this size |
//! | discharge law, bleed and valves | Cq_max 0.7, λ_crit 1000 | estimates to start from (not measured values) |
//! | FSD constant orifice | short-orifice law, bore 1 mm long (L/d 5) | Lichtarowicz et al. 1965; the auxiliary piston's wall |
//! | FSD clearance gap | 27 µm radial, 5 mm land | **calibrated** to the static DVR facts (the orifice alone gives η = 0.006 at 1.911 Hz) |
//! | compression FSD valve | d_c1 × (A_p/A_a)^¼, K_d, F_pre × (A_p/A_a)^−½ | equal open-phase force (regulated Δp × area); the split is **calibrated** |
//! | FSD refill check valve | 1 mm², cracking 0.2 bar | resets within ≈ 7 ms; 3 mm² made the FSD loop leave the conventional one at 5 Hz (**calibration**) |
//! | head valve | 50 mm², pilot range 10 bar | rod-volume outlet in compression; 10 bar: Newton robust, below the FSD's 13 bar |
//! | foot valve | 50 mm², cracking 0.1 bar | refill without cavitation at 0.3 m/s |
//! | reservoir | 2 bar abs, 0.3 L gas, 0.2 L oil | lightly pressurised yaw-damper reservoir; oil ≫ rod volume |
//! | dead volumes | 10 cm³ (r), 20 cm³ (c) | passages, foot-valve body |
//! | piston length | 40 mm | carries both stacks and both FSD valves |
//! | joint stiffness | 20 MN/m (two joints in series) | typical yaw-damper end bushes |
//! | cavitation floor | 2 kPa | vapour pressure order of mineral oil |
//! | FSD port | groove π d_c2 × 1.5 mm beyond h_c | see above |
//! | FSD end stop | 5 mm | above the study's largest h_c (2.6 mm) plus the port |
//!
//! # Calibration to the reference damper (1 ms coupling, `cargo test --release -p damper-proc`)
//! Figures and the before/after table of the reference facts are in `docs/validation.md`.
//! Conventional, 25 mm: knee 16.1 kN at 0.017 m/s, fastest point 19.5 / 19.7 kN (rebound /
//! compression), 0.064 Hz point 9.5 / 9.6 kN. FSD, valve state η 0.942 / 0.922 / 0.867 / 0.720 /
//! 0.711 / 0.544 at 0.064 … 1.911 Hz (targets 0.90 ± 0.05 and 0.50 ± 0.05, monotone); open-phase
//! force 4.0–4.2 kN rebound, 4.2–4.5 kN compression; switching (η < 0.05) at 2.06 Hz (2 mm) and
//! 2.89 Hz (4 mm). Calibrated quantities: the stage geometry, the FSD clearance, the
//! compression-valve split and the refill check-valve area (above); each is set against a fact of
//! the reference study, none against a vehicle result.
//!
//! Known asymmetry: at 0.5 mm the air in the oil makes rebound softer than compression
//! (4.5 vs 8.5 kN at 15 Hz, conventional and FSD alike): a small stroke at the 2 bar
//! reservoir pressure compresses the entrained air of the rebound chamber (β_e ≈ 0.3 GPa at
//! 2 bar) before its pressure rises; not a valve effect.

pub mod fluid;
pub mod model;
pub mod params;
pub mod thermal;

pub use fluid::{OilParams, OrificeLaw, ShortOrificeLaw};
pub use model::HydraulicDamper;
pub use params::{FsdParams, HydraulicParams, ValveStage};
pub use thermal::{OilTemperatureLaw, ThermalParams};

#[cfg(test)]
mod tests;
