//! Validation of the locomotive model against closed-form results and equilibrium facts.

use super::creep_linear::LinearCreep;
use super::fixture::{cone, loco_on, tangent};
use super::linear::{LinearMaxwell, ModeKind, modal_analysis};
use super::*;
use approx::assert_relative_eq;

/// Static equilibrium (the reference locomotive's masses plus the ASSUMED drives): the eight wheel
/// loads sum to the vehicle weight, hand-summed as 41.9 t + 2 × 3.441 t + 4 × (2.434 t
/// wheelset + 2.3 t motor + 0.5 t hollow shaft) = 69.718 t, and are equal, at t = 0 and after 1 s
/// of running on perfect track, and the static state is an equilibrium (all 78 accelerations zero:
/// this also checks that the unequal preloads of the motor mounts balance the hollow shaft's moment
/// about the motor's centre of mass).
#[test]
fn static_wheel_loads_sum_to_the_vehicle_weight_and_are_balanced() {
    let mut loco = loco_on(0.10, tangent(), 200.0 / 3.6);
    let w = loco.params().total_mass_kg() * GRAVITY_M_PER_S2;
    assert_relative_eq!(
        w,
        (41_900.0 + 2.0 * 3_441.0 + 4.0 * (2_434.0 + 2_300.0 + 500.0)) * 9.80665,
        max_relative = 1e-12
    );
    assert_relative_eq!(w, 69_718.0 * 9.80665, max_relative = 1e-12);
    let s0 = loco.initialize();
    let e = loco.rhs(0.0, &loco.q, &loco.v, &[0.0; 4]);
    for (i, a) in e.acc.iter().enumerate() {
        assert!(
            a.abs() < 1e-9,
            "acceleration of DOF {i} at the static state: {a}"
        );
    }
    let mut out = s0;
    for _ in 0..1000 {
        out = loco.step(&ForceInput::default(), 1e-3);
    }
    for sig in [s0, out] {
        let sum: f64 = sig.wheel_vertical_force_n.iter().sum();
        assert_relative_eq!(sum, w, max_relative = 1e-9);
        for q in sig.wheel_vertical_force_n {
            assert_relative_eq!(q, w / 8.0, max_relative = 1e-9);
        }
    }
}

/// Straight perfect track, centred start: by symmetry the lateral response must be exactly
/// zero (any lateral force imbalance in the contact, creep or suspension code would show).
#[test]
fn straight_perfect_track_gives_zero_lateral_response() {
    for conicity in [0.04, 0.70] {
        let mut loco = loco_on(conicity, tangent(), 200.0 / 3.6);
        loco.initialize();
        let (mut disp, mut force, mut acc): (f64, f64, f64) = (0.0, 0.0, 0.0);
        let amax = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for _ in 0..2000 {
            let s = loco.step(&ForceInput::default(), 1e-3);
            disp = disp
                .max(amax(&s.wheelset_lateral_m))
                .max(amax(&s.wheelset_yaw_rad))
                .max(amax(&s.frame_lateral_m))
                .max(amax(&s.frame_yaw_rad))
                .max(amax(&s.damper_stroke_m))
                .max(amax(&s.damper_velocity_m_per_s))
                .max(amax(&[s.carbody_lateral_m, s.carbody_yaw_rad]));
            let ysum: f64 = s.wheel_lateral_force_n.iter().sum();
            force = force.max(amax(&s.wheelset_lateral_force_n)).max(ysum.abs());
            acc = acc
                .max(amax(&s.carbody_lateral_accel_m_per_s2))
                .max(amax(&s.frame_lateral_accel_m_per_s2));
        }
        eprintln!(
            "conicity {conicity}: max lateral displacement/rotation/stroke {disp:e}, force {force:e} N, acceleration {acc:e} m/s²"
        );
        // Round-off only: 1e-12 m or rad, 1e-6 N (1e-11 of the wheel load), 1e-9 m/s².
        assert!(disp < 1e-12 && force < 1e-6 && acc < 1e-9);
    }
}

/// Klingel's formula: a free wheelset on a cone of conicity λ runs a kinematic sine of wavelength
/// L = 2π √(r0 b0 / λ). Measured from the zero crossings of the wheelset's lateral displacement
/// over three cycles, at 10 m/s with the locomotive's wheelset inertia and creep stand-in.
#[test]
fn free_wheelset_wavelength_matches_klingel() {
    let p = LocomotiveParams::default();
    for conicity in [0.04, 0.20] {
        let creep = Arc::new(LinearCreep::from_params(&p));
        let axle_load = p.total_mass_kg() * GRAVITY_M_PER_S2 / 4.0;
        let mut w = FreeWheelset::new(&p, cone(conicity), creep, 10.0, axle_load).unwrap();
        w.q[0] = 1e-3;
        let klingel = 2.0 * std::f64::consts::PI * (0.625 * 0.7465 / conicity).sqrt();
        let mut crossings = Vec::new();
        let mut prev = (w.s_m, w.q[0]);
        let dt = 2e-4;
        while crossings.len() < 4 && w.s_m < 6.0 * klingel {
            w.step(dt);
            if prev.1 < 0.0 && w.q[0] >= 0.0 {
                crossings.push(prev.0 + (w.s_m - prev.0) * (-prev.1) / (w.q[0] - prev.1));
            }
            prev = (w.s_m, w.q[0]);
        }
        assert_eq!(
            crossings.len(),
            4,
            "conicity {conicity}: too few zero crossings"
        );
        let measured = (crossings[3] - crossings[0]) / 3.0;
        eprintln!(
            "conicity {conicity}: Klingel {klingel:.3} m, measured {measured:.3} m, amplitude now {:.2e} m",
            w.q[0].abs()
        );
        assert_relative_eq!(measured, klingel, max_relative = 0.05);
    }
}

/// RK4's stability bound on the negative real axis is |hλ| = 2.785. The largest |λ| of the
/// linearised locomotive at the lowest speed studied (43 km/h, where the creep damping 2f/V is
/// largest) and the highest conicity, times the default sub-step, must stay below 2.5.
#[test]
fn rk4_step_is_inside_the_stability_region() {
    let loco = loco_on(0.70, tangent(), 43.0 / 3.6);
    let m = modal_analysis(&loco, Some(LinearMaxwell::preset(800e3))).unwrap();
    let rho = m.spectral_radius();
    let h = loco.params().max_substep_s;
    eprintln!(
        "spectral radius at 43 km/h: {rho:.1} 1/s, h·ρ = {:.3}",
        h * rho
    );
    assert!(h * rho < 2.5, "h·ρ = {}", h * rho);
}

/// Hunting stability at 200 km/h (the reference study's straight scenarios), C200 and C800 as
/// linear Maxwell elements (the presets' series stiffness), conicity 0.04 and 0.70 (cones, creep
/// stand-in). Prints the lowest-damped bogie-lateral and carbody-lateral modes. Asserts the physics
/// the FSD damper is designed around (the FSD valve's design intent: low force at low frequency,
/// conventional force at high frequency): at high conicity more yaw damping (C800) damps the
/// high-frequency bogie hunting mode more than C200; at low conicity the lowest-damped lateral mode
/// is a low-frequency (< 1.5 Hz) carbody/bogie mode that C800 damps *less* than C200 (carbody
/// hunting, worsened by the stiffer coupling of bogie and carbody). Also: the bogie-lateral
/// frequency at 0.04 lies between the rigid-bogie and free-wheelset Klingel frequencies (Klingel's
/// formula).
#[test]
fn hunting_modes_for_c200_and_c800() {
    let v = 200.0 / 3.6;
    let mut r = std::collections::HashMap::new();
    for conicity in [0.04, 0.70] {
        for c in [200e3, 800e3] {
            let loco = loco_on(conicity, tangent(), v);
            let m = modal_analysis(&loco, Some(LinearMaxwell::preset(c))).unwrap();
            // Hunting band 0.2–15 Hz: up to above the free wheelset's kinematic frequency at
            // λe 0.70 (10.8 Hz at 200 km/h); above it lie the lightly damped wheelset-on-coupling
            // and drive modes (≈ 20–120 Hz), which are not hunting.
            let bogie = m
                .lowest_damped_between(ModeKind::BogieLateral, 0.2, 15.0)
                .unwrap();
            let body = m
                .lowest_damped_between(ModeKind::CarbodyLateral, 0.2, 15.0)
                .unwrap();
            let lowest = m
                .modes
                .iter()
                .copied()
                .find(|x| {
                    matches!(x.kind, ModeKind::BogieLateral | ModeKind::CarbodyLateral)
                        && x.frequency_hz > 0.2
                        && x.frequency_hz <= 15.0
                })
                .unwrap();
            eprintln!(
                "λe {conicity:.2} C{:.0}: bogie-lateral {:.3} Hz ζ {:.4} | carbody-lateral {:.3} Hz ζ {:.4} | lowest lateral {:.3} Hz ζ {:.4}",
                c / 1e3,
                bogie.frequency_hz,
                bogie.damping_ratio,
                body.frequency_hz,
                body.damping_ratio,
                lowest.frequency_hz,
                lowest.damping_ratio
            );
            r.insert(
                ((conicity * 100.0) as i64, (c / 1e3) as i64),
                (bogie, body, lowest),
            );
        }
    }
    let b = r[&(4, 200)].0;
    let l = 2.0 * std::f64::consts::PI * (0.625 * 0.7465 / 0.04f64).sqrt();
    let f_wheelset = v / l;
    let f_bogie = v / (l * (1.0 + (1.45f64 / 0.7465).powi(2)).sqrt());
    assert!(
        b.frequency_hz > 0.8 * f_bogie && b.frequency_hz < 1.2 * f_wheelset,
        "{} Hz vs [{f_bogie}, {f_wheelset}]",
        b.frequency_hz
    );
    assert!(
        r[&(70, 800)].0.damping_ratio > r[&(70, 200)].0.damping_ratio,
        "λe 0.70: C800 should damp bogie hunting more than C200"
    );
    let (lo200, lo800) = (r[&(4, 200)].2, r[&(4, 800)].2);
    assert!(lo200.frequency_hz < 1.5 && lo800.frequency_hz < 1.5);
    assert!(
        lo800.damping_ratio < lo200.damping_ratio,
        "λe 0.04: C800 should damp the low-frequency mode less than C200"
    );
}

/// Parameters round-trip through TOML with defaults for missing fields, unknown fields are
/// refused, and a bad value is reported with its dotted field name.
#[test]
fn params_parse_with_defaults_and_name_bad_fields() {
    let p: LocomotiveParams = toml::from_str("carbody_mass_kg = 40000.0\n").unwrap();
    assert_eq!(p.carbody_mass_kg, 40_000.0);
    assert_eq!(p.wheelbase_m, 2.9);
    assert!(toml::from_str::<LocomotiveParams>("wheel_base = 2.9\n").is_err());
    let back: LocomotiveParams =
        toml::from_str(&toml::to_string(&LocomotiveParams::default()).unwrap()).unwrap();
    assert_eq!(back, LocomotiveParams::default());
    let bad = LocomotiveParams {
        primary_stiffness_n_per_m: [15e6, -1.0, 1.4e6],
        ..Default::default()
    };
    let e = bad.validate("vehicle").unwrap_err();
    assert_eq!(e.field, "vehicle.primary_stiffness_n_per_m[1]");
    let p = LocomotiveParams::default();
    let err = Locomotive::new(
        p,
        cone(0.1),
        Arc::new(LinearCreep::from_params(&p)),
        tangent(),
        0.0,
    )
    .unwrap_err();
    assert!(err.to_string().contains("speed_m_per_s"), "{err}");
}

/// Sign convention of the damper coupling (schemas: force positive in tension, stroke positive
/// in extension): a tension force on one damper pulls its end points together, so starting from
/// rest its stroke must become negative (compression: positive), while the dampers of the other
/// bogie barely move; a yaw couple (tension on one side, compression on the other of the same
/// bogie) shortens the tensioned damper and extends its partner. Each position index acts on
/// its own end points (front = bogie 1, left = +y).
#[test]
fn tension_shortens_the_damper_it_acts_on() {
    for pos in 0..4 {
        for sign in [1.0, -1.0] {
            for couple in [false, true] {
                let mut loco = loco_on(0.10, tangent(), 200.0 / 3.6);
                loco.initialize();
                let partner = pos ^ 1;
                let mut f = [0.0; 4];
                f[pos] = sign * 5e3;
                if couple {
                    f[partner] = -sign * 5e3;
                }
                let mut s = VehicleSignals::default();
                for _ in 0..10 {
                    s = loco.step(&ForceInput::held(f), 1e-3);
                }
                assert!(
                    sign * s.damper_stroke_m[pos] < 0.0,
                    "position {pos}, forces {f:?}: stroke {}",
                    s.damper_stroke_m[pos]
                );
                if couple {
                    assert!(
                        sign * s.damper_stroke_m[partner] > 0.0,
                        "partner {partner}, forces {f:?}: {}",
                        s.damper_stroke_m[partner]
                    );
                }
                for o in [(pos + 2) % 4, (partner + 2) % 4] {
                    assert!(
                        s.damper_stroke_m[o].abs() < 0.1 * s.damper_stroke_m[pos].abs(),
                        "other bogie {o}: {}",
                        s.damper_stroke_m[o]
                    );
                }
            }
        }
    }
}

/// Left/right mirror symmetry of the whole model (elements, motors, hollow shafts, contact): a
/// lateral displacement and yaw of wheelset 1 of +δ and of −δ give mirrored runs on perfect
/// track at 200 km/h (cone 0.10, no yaw-damper force): every lateral displacement, yaw and
/// lateral force changes sign, every vertical wheel load swaps left ↔ right, and the motors' and
/// hollow shafts' lateral, roll and yaw coordinates change sign while their x, z and pitch do not.
#[test]
fn left_right_mirror_symmetry_with_the_drives() {
    let run = |sign: f64| {
        let mut loco = loco_on(0.10, tangent(), 200.0 / 3.6);
        loco.disturb_wheelset(0, sign * 2e-3, sign * 1e-3);
        loco.initialize();
        let mut s = VehicleSignals::default();
        for _ in 0..300 {
            s = loco.step(&ForceInput::default(), 1e-3);
        }
        (s, loco.state().0, loco.static_state())
    };
    let (a, qa, q0) = run(1.0);
    let (b, qb, _) = run(-1.0);
    let close = |x: f64, y: f64, scale: f64, what: &str| {
        assert!((x - y).abs() <= 1e-9 * scale, "{what}: {x} vs {y}")
    };
    assert!(
        a.wheelset_lateral_m[0].abs() > 1e-5,
        "the disturbance must still be visible: {}",
        a.wheelset_lateral_m[0]
    );
    for k in 0..4 {
        close(
            a.wheelset_lateral_m[k],
            -b.wheelset_lateral_m[k],
            1e-3,
            "wheelset y",
        );
        close(
            a.wheelset_yaw_rad[k],
            -b.wheelset_yaw_rad[k],
            1e-3,
            "wheelset yaw",
        );
        close(
            a.wheelset_lateral_force_n[k],
            -b.wheelset_lateral_force_n[k],
            1e5,
            "wheelset H",
        );
        close(
            a.wheel_vertical_force_n[2 * k],
            b.wheel_vertical_force_n[2 * k + 1],
            1e5,
            "Q left/right",
        );
        close(
            a.wheel_lateral_force_n[2 * k],
            -b.wheel_lateral_force_n[2 * k + 1],
            1e5,
            "Y left/right",
        );
    }
    for j in 0..2 {
        close(a.frame_lateral_m[j], -b.frame_lateral_m[j], 1e-3, "frame y");
        close(a.frame_yaw_rad[j], -b.frame_yaw_rad[j], 1e-3, "frame yaw");
    }
    // Motors (x y z φ θ ψ) and hollow shafts (x y z φ ψ).
    let mut lateral_seen = 0.0f64;
    for k in 0..4 {
        let (m, h) = (34 + 6 * k, 58 + 5 * k);
        for (i, odd) in [
            (m, false),
            (m + 1, true),
            (m + 2, false),
            (m + 3, true),
            (m + 4, false),
            (m + 5, true),
            (h, false),
            (h + 1, true),
            (h + 2, false),
            (h + 3, true),
            (h + 4, true),
        ] {
            let (da, db) = (qa[i] - q0[i], qb[i] - q0[i]);
            if odd {
                close(da, -db, 1e-3, &format!("DOF {i} (antisymmetric)"));
                lateral_seen = lateral_seen.max(da.abs());
            } else {
                close(da, db, 1e-3, &format!("DOF {i} (symmetric)"));
            }
        }
    }
    assert!(
        lateral_seen > 1e-6,
        "the drives must have moved laterally: {lateral_seen}"
    );
}

/// The Jacobian rows/columns of the given DOFs: `∂acc_i/∂q_j` (the other bodies held at their
/// static positions, i.e. clamped).
fn clamped_block(loco: &Locomotive, dofs: &[usize]) -> Vec<Vec<f64>> {
    let a = super::linear::jacobian(loco, None);
    dofs.iter()
        .map(|&i| dofs.iter().map(|&j| a[(NDOF + i, j)]).collect())
        .collect()
}

/// ω² of the undamped 2-DOF chain `m1` (spring `k1` to ground, `k12` to `m2`), `m2` (`k2` to
/// ground), closed form: roots of `m1 m2 ω⁴ − (k11 m2 + k22 m1) ω² + k11 k22 − k12² = 0`.
fn chain_omega2(m1: f64, m2: f64, k1: f64, k12: f64, k2: f64) -> [f64; 2] {
    let (k11, k22) = (k1 + k12, k12 + k2);
    let (a, b, c) = (m1 * m2, k11 * m2 + k22 * m1, k11 * k22 - k12 * k12);
    let d = (b * b - 4.0 * a * c).sqrt();
    [(b - d) / (2.0 * a), (b + d) / (2.0 * a)]
}

/// ω² of a 2×2 block `A = −M⁻¹K` (eigenvalues −ω²), ascending.
fn block_omega2(a: &[Vec<f64>]) -> [f64; 2] {
    let (tr, det) = (a[0][0] + a[1][1], a[0][0] * a[1][1] - a[0][1] * a[1][0]);
    let d = (0.25 * tr * tr - det).sqrt();
    [-(0.5 * tr + d), -(0.5 * tr - d)]
}

/// Each drive element against a closed form, with the frame and wheelset clamped (the Jacobian
/// block of one motor and its hollow shaft, all other DOFs held):
/// * lateral and vertical: the motor on its 4 mounts (4 k_mount) coupled to the hollow shaft by
///   the 2 bearings (2 k_bearing), the hollow shaft tied to the wheelset by the 2 coupling ends
///   (2 k_coupling): a 2-DOF chain whose two ω² have a closed form (`chain_omega2`), 1e-6;
///   the lower one is the "motor on its mounts" mode, printed in Hz;
/// * motor yaw on its mounts (the hollow shaft held): `I_z ω² = 4 (k_x l_y² + k_y l_x²)
///   + 2 k_bx b² + 2 k_by d²` with `d` the axle–motor distance and `b` the bearing half-spacing;
/// * hollow-shaft yaw (motor held): `I_z ω² = 2 k_bx b² + 2 k_cx c²` with `c` the coupling
///   half-spacing;
/// * hollow-shaft vertical on the coupling alone (bearing stiffness set to the smallest value
///   the validation accepts, 1e-3 N/m, motor held): `m ω² = 2 k_cz`.
///
/// Same for all four drives (the assembly's indices and fore–aft mirroring).
#[test]
fn drive_elements_match_closed_form_frequencies() {
    let p = LocomotiveParams::default();
    let loco = loco_on(0.10, tangent(), 200.0 / 3.6);
    let (mm, mh) = (p.motor_mass_kg, p.hollow_shaft_mass_kg);
    let (km, kb, kc) = (
        p.motor_mount_stiffness_n_per_m,
        p.hollow_shaft_bearing_stiffness_n_per_m,
        p.coupling_stiffness_n_per_m,
    );
    for k in 0..4 {
        let (m, h) = (34 + 6 * k, 58 + 5 * k);
        for (dir, mi, hi) in [(1, m + 1, h + 1), (2, m + 2, h + 2)] {
            let got = block_omega2(&clamped_block(&loco, &[mi, hi]));
            let want = chain_omega2(mm, mh, 4.0 * km[dir], 2.0 * kb[dir], 2.0 * kc[dir]);
            if k == 0 {
                let hz = |w2: f64| w2.sqrt() / (2.0 * std::f64::consts::PI);
                eprintln!(
                    "drive {k} {}: {:.3} / {:.3} Hz (closed form {:.3} / {:.3} Hz)",
                    ["x", "y", "z"][dir],
                    hz(got[0]),
                    hz(got[1]),
                    hz(want[0]),
                    hz(want[1])
                );
            }
            for i in 0..2 {
                assert_relative_eq!(got[i], want[i], max_relative = 1e-6);
            }
        }
        let yaw_m = -clamped_block(&loco, &[m + 5])[0][0];
        let (lx, ly) = (
            p.motor_mount_longitudinal_half_spacing_m,
            p.motor_mount_lateral_half_spacing_m,
        );
        let (b, d, c) = (
            p.hollow_shaft_bearing_half_spacing_m,
            p.motor_axle_distance_m,
            p.coupling_half_spacing_m,
        );
        let want =
            (4.0 * (km[0] * ly * ly + km[1] * lx * lx) + 2.0 * kb[0] * b * b + 2.0 * kb[1] * d * d)
                / p.motor_inertia_kg_m2[2];
        assert_relative_eq!(yaw_m, want, max_relative = 1e-6);
        let yaw_h = -clamped_block(&loco, &[h + 4])[0][0];
        let want = (2.0 * kb[0] * b * b + 2.0 * kc[0] * c * c) / p.hollow_shaft_inertia_kg_m2[2];
        assert_relative_eq!(yaw_h, want, max_relative = 1e-6);
    }
    let soft = LocomotiveParams {
        hollow_shaft_bearing_stiffness_n_per_m: [1e-3; 3],
        ..p
    };
    let loco = Locomotive::new(
        soft,
        cone(0.10),
        Arc::new(LinearCreep::from_params(&soft)),
        tangent(),
        200.0 / 3.6,
    )
    .unwrap();
    let z = -clamped_block(&loco, &[58 + 2])[0][0];
    assert_relative_eq!(z, 2.0 * kc[2] / mh, max_relative = 1e-6);
}

/// Every locomotive scenario (scenarios/*.toml with a `[vehicle.params]` table) writes out every
/// field of [`LocomotiveParams`] (the drive parameters included), and their values are the
/// documented defaults.
#[test]
fn scenario_files_write_out_every_locomotive_parameter() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let all: toml::Table =
        toml::from_str(&toml::to_string(&LocomotiveParams::default()).unwrap()).unwrap();
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap().flatten() {
        let path = entry.path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let doc: toml::Table = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let Some(params) = doc
            .get("vehicle")
            .and_then(|v| v.get("params"))
            .and_then(|v| v.as_table())
        else {
            continue;
        };
        for key in all.keys() {
            assert!(
                params.contains_key(key),
                "{}: [vehicle.params] lacks {key}",
                path.display()
            );
        }
        let p: LocomotiveParams = params.clone().try_into().unwrap();
        assert_eq!(p, LocomotiveParams::default(), "{}", path.display());
        n += 1;
    }
    assert!(n >= 4, "expected the four locomotive scenarios, found {n}");
}
