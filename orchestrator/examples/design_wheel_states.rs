//! Designs the three wheel profiles of the reference study's wheel–rail states (EN 15302 conicity
//! 0.04, 0.10, 0.70 at 3 mm on the 1:40 UIC60 rail, gauge 1435 mm, flange back 1353 mm,
//! r0 = 0.625 m) from the S1002 wheel of the Manchester benchmark, and writes them to
//! `vehicle-proc/data/`.
//!
//! Low and normal (profile coordinates, y toward the field side, z = radius increase): the
//! S1002 flange and flange root are kept for y ≤ y_b, where y_b is the point at which the
//! S1002 tread slope equals the taper t; beyond it the tread is a cone of taper t (the
//! `shape` family also allows a hollow parabola, which the scans showed to give negative
//! centre conicity at this flange back, so it is not used). The joint is C¹.
//!
//! High (ASSUMED construction, a hollow-worn wheel): the S1002 with a wear band removed from
//! its radius (`band_worn`): radius loss 0 outside y1 < y < y2, rising as a half cosine from
//! y1 = −48 mm (on the flange flank) to its maximum of 4 mm at y_p = +12.5 mm (the running band
//! at flange back 1353 mm) and falling as a half cosine to 0 at y2 = +58 mm (C¹ at all three
//! points). It is a tread hollow combined with flange-root wear; the four numbers were chosen
//! from `scan band` grids as the shape whose conicity stays in 0.60–0.80 over 1–4 mm with no
//! step (an earlier, symmetric band −22…+45 mm (`hollow_worn`) reached only about 0.41 at
//! 3 mm, and symmetric cos² hollows (`tread_hollow`) give a conicity that falls steeply with
//! amplitude). The previous high state, an S1002 with its flange moved 6 mm toward the tread
//! (`thick_flange`), had a flange step (0.64 at 2 mm, 1.63 at 4 mm) and was replaced.
//! Every profile is shifted so that z(0) = 0 (the nominal radius at the tread datum).
//! Scans: `… -- scan <taper> <1/R…>`, `… -- scan worn <y1_mm> <y2_mm> <depth_mm…>`,
//! `… -- scan thick <shift_mm…>`, `… -- scan hollow <centre_mm> <width_mm> <depth_mm…>`,
//! `… -- scan band <y1_mm,…> <yp_mm,…> <y2_mm,…> <depth_mm,…>` (grid, best 15 printed);
//! `… -- curves` rewrites only the CSV curves; `… -- table` prints λe at 1–5 mm of the shipped
//! files and draws `docs/wheel_rail_states_conicity.png`.
//! Run: `cargo run --release -p orchestrator --example design_wheel_states [scan]`.
#![allow(clippy::unwrap_used)] // a bench/example program: a failure ends it with its location
use vehicle_proc::wheelrail::{conicity::equivalent_conicity, contact::*, profile::*};

fn shape(s1002: &Profile, taper: f64, hollow_curv_1_per_m: f64) -> Profile {
    let slope = |y: f64| -(s1002.z_at(y + 2.5e-4) - s1002.z_at(y - 2.5e-4)) / 5e-4;
    // y_b: walking from the datum toward the flange, first point whose slope reaches the taper
    let mut yb = 0.0;
    while slope(yb) < taper && yb > -0.035 {
        yb -= 1e-5;
    }
    let zb = s1002.z_at(yb);
    let mut pts: Vec<(f64, f64)> = s1002
        .y_m
        .iter()
        .zip(&s1002.z_m)
        .filter(|(y, _)| **y <= yb)
        .map(|(&y, &z)| (y, z))
        .collect();
    let mut y = yb + 2e-4;
    while y <= s1002.y_max_m() + 1e-9 {
        let d = y - yb;
        // the hollow ends where its slope returns to zero (flat beyond: no false flange)
        pts.push((y, zb - taper * d + 0.5 * hollow_curv_1_per_m * d * d));
        y += 2e-4;
    }
    let p = Profile::from_points("tmp", ProfileKind::Wheel, &pts).unwrap();
    let z0 = p.z_at(0.0);
    let pts: Vec<(f64, f64)> = p
        .y_m
        .iter()
        .zip(&p.z_m)
        .map(|(&y, &z)| (y, z - z0))
        .collect();
    Profile::from_points(
        format!("S1002-based taper {taper:.5} hollow 1/R {hollow_curv_1_per_m:.4} 1/m"),
        ProfileKind::Wheel,
        &pts,
    )
    .unwrap()
}

/// S1002 with hollow tread wear: radius loss `depth_m`·sin²(π (y − y1)/(y2 − y1)) over the
/// tread band y1 = −22 mm … y2 = +45 mm (C¹ at both ends, deepest at y = 11.5 mm), flange and
/// flange root unworn.
fn hollow_worn(s1002: &Profile, depth_m: f64, y1: f64, y2: f64) -> Profile {
    let pts: Vec<(f64, f64)> = s1002
        .y_m
        .iter()
        .zip(&s1002.z_m)
        .map(|(&y, &z)| {
            let b = if y > y1 && y < y2 {
                (std::f64::consts::PI * (y - y1) / (y2 - y1)).sin().powi(2)
            } else {
                0.0
            };
            (y, z - depth_m * b)
        })
        .collect();
    let p = Profile::from_points("tmp", ProfileKind::Wheel, &pts).unwrap();
    let z0 = p.z_at(0.0);
    let pts: Vec<(f64, f64)> = p
        .y_m
        .iter()
        .zip(&p.z_m)
        .map(|(&y, &z)| (y, z - z0))
        .collect();
    Profile::from_points(
        format!(
            "S1002 with hollow tread wear {:.4} mm (band {:.1}..{:.1} mm)",
            depth_m * 1e3,
            y1 * 1e3,
            y2 * 1e3
        ),
        ProfileKind::Wheel,
        &pts,
    )
    .unwrap()
}

/// S1002 with the flange and flange root moved `shift_m` toward the field side (a thicker
/// flange, equivalent to a smaller flangeway clearance), the tread for y ≥ +10 mm unchanged and
/// the band between compressed smoothly: z(y) = z_S1002(y − shift·s(y)), s = 1 for
/// y ≤ −30 mm, 0 for y ≥ +10 mm, a half-cosine ramp between (C¹).
fn thick_flange(s1002: &Profile, shift_m: f64) -> Profile {
    let (ya, yc) = (-0.030, 0.010);
    let ramp = |y: f64| {
        if y <= ya {
            1.0
        } else if y >= yc {
            0.0
        } else {
            0.5 * (1.0 + (std::f64::consts::PI * (y - ya) / (yc - ya)).cos())
        }
    };
    let mut pts = Vec::new();
    let mut y = s1002.y_min_m() + shift_m;
    while y <= s1002.y_max_m() {
        pts.push((y, s1002.z_at(y - shift_m * ramp(y))));
        y += 1e-4;
    }
    // keep the steep flange back as in the file (shifted)
    let p = Profile::from_points("tmp", ProfileKind::Wheel, &pts).unwrap();
    let z0 = p.z_at(0.0);
    let pts: Vec<(f64, f64)> = p
        .y_m
        .iter()
        .zip(&p.z_m)
        .map(|(&y, &z)| (y, z - z0))
        .collect();
    Profile::from_points(
        format!(
            "S1002 with flange moved {:.4} mm toward the tread",
            shift_m * 1e3
        ),
        ProfileKind::Wheel,
        &pts,
    )
    .unwrap()
}

/// S1002 with a tread hollow: radius loss `depth_m`·cos²(π (y − y_c)/w) for |y − y_c| < w/2.
fn tread_hollow(s1002: &Profile, depth_m: f64, width_m: f64, centre_m: f64) -> Profile {
    let pts: Vec<(f64, f64)> = s1002
        .y_m
        .iter()
        .zip(&s1002.z_m)
        .map(|(&y, &z)| {
            let u = (y - centre_m) / width_m;
            let b = if u.abs() < 0.5 {
                (std::f64::consts::PI * u).cos().powi(2)
            } else {
                0.0
            };
            (y, z - depth_m * b)
        })
        .collect();
    let p = Profile::from_points("tmp", ProfileKind::Wheel, &pts).unwrap();
    let z0 = p.z_at(0.0);
    let pts: Vec<(f64, f64)> = p
        .y_m
        .iter()
        .zip(&p.z_m)
        .map(|(&y, &z)| (y, z - z0))
        .collect();
    Profile::from_points(
        format!(
            "S1002 with tread hollow {:.3} mm deep, {:.1} mm wide, centred at {:.1} mm",
            depth_m * 1e3,
            width_m * 1e3,
            centre_m * 1e3
        ),
        ProfileKind::Wheel,
        &pts,
    )
    .unwrap()
}

/// High state (ASSUMED, a constructed worn wheel): depth of the radius loss of the wear band at
/// its deepest point, m. Hollow (tread) wear in service is described e.g. by Fröhling, Ekberg &
/// Kabo, "The detrimental effects of hollow wear — field experiences and numerical
/// simulations", Wear 265 (2008) 1283–1291; the value here is not taken from it: 4 mm was
/// chosen with the band limits below from the `scan band` grid as the shape whose EN 15302
/// conicity stays in 0.60–0.80 over 1–4 mm at flange back 1353 mm. Not a measured profile.
const HIGH_DEPTH_M: f64 = 4.0e-3;
/// High state (ASSUMED): flange-side end of the wear band (wheel-profile y, toward the field
/// side positive), m: on the flange flank, so that the flange root is worn too (0.8 mm radius
/// loss at y = −30 mm), as on a wheel with combined tread hollow and flange-root wear.
const HIGH_BAND_START_M: f64 = -48.0e-3;
/// High state (ASSUMED): deepest point of the hollow, m (+12.5 mm: the running band of the
/// centred wheelset at flange back 1353 mm, whose centred contact on S1002 is at about +11 mm).
const HIGH_DEEPEST_M: f64 = 12.5e-3;
/// High state (ASSUMED): field-side end of the wear band, m (+58 mm, near the outer edge of the
/// S1002 tread; the wear ends C¹ there, no false flange beyond the S1002 chamfer).
const HIGH_BAND_END_M: f64 = 58.0e-3;

/// Radius loss of an asymmetric wear band: 0 outside (y1, y2), `depth_m` at y_p, half-cosine
/// flanks on each side (C¹ everywhere).
fn wear_band(y: f64, depth_m: f64, y1: f64, yp: f64, y2: f64) -> f64 {
    use std::f64::consts::PI;
    if y <= y1 || y >= y2 {
        0.0
    } else if y <= yp {
        depth_m * 0.5 * (1.0 - (PI * (y - y1) / (yp - y1)).cos())
    } else {
        depth_m * 0.5 * (1.0 + (PI * (y - yp) / (y2 - yp)).cos())
    }
}

fn band_worn(s1002: &Profile, depth_m: f64, y1: f64, yp: f64, y2: f64) -> Profile {
    let pts: Vec<(f64, f64)> = s1002
        .y_m
        .iter()
        .zip(&s1002.z_m)
        .map(|(&y, &z)| (y, z - wear_band(y, depth_m, y1, yp, y2)))
        .collect();
    let p = Profile::from_points("tmp", ProfileKind::Wheel, &pts).unwrap();
    let z0 = p.z_at(0.0);
    let pts: Vec<(f64, f64)> = p
        .y_m
        .iter()
        .zip(&p.z_m)
        .map(|(&y, &z)| (y, z - z0))
        .collect();
    Profile::from_points(
        format!(
            "S1002 with a tread hollow {:.3} mm deep at {:.1} mm, band {:.1}..{:.1} mm",
            depth_m * 1e3,
            yp * 1e3,
            y1 * 1e3,
            y2 * 1e3
        ),
        ProfileKind::Wheel,
        &pts,
    )
    .unwrap()
}

fn curve_cost(w: &Profile, rail: &Profile) -> (f64, Vec<f64>) {
    let Ok(t) = ContactTable::build(w, rail, &WheelsetParams::default()) else {
        return (f64::INFINITY, vec![]);
    };
    let dr = t.delta_r();
    let c: Vec<f64> = (1..=14)
        .map(|i| equivalent_conicity(&dr, i as f64 * 5e-4).unwrap_or(f64::NAN))
        .collect();
    let dev = c[1..8].iter().map(|v| (v - 0.7).abs()).fold(0.0, f64::max);
    let jump = c[1..]
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    // largest Δr step between table rows inside the flangeway (|y| < 8 mm), mm, reported last
    let dr_jump = dr
        .y_m
        .iter()
        .zip(dr.delta_r_m.windows(2))
        .filter(|(y, _)| y.abs() < 0.008)
        .map(|(_, w)| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    let cost = dev + 0.5 * jump;
    let mut c = c;
    c.push(dr_jump * 1e3);
    (if cost.is_nan() { f64::INFINITY } else { cost }, c)
}

fn curve_summary(w: &Profile, rail: &Profile) -> String {
    let Ok(t) = ContactTable::build(w, rail, &WheelsetParams::default()) else {
        return "table failed".into();
    };
    let dr = t.delta_r();
    let c: Vec<f64> = (1..=14)
        .map(|i| equivalent_conicity(&dr, i as f64 * 5e-4).unwrap_or(f64::NAN))
        .collect();
    let jump = c
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    use vehicle_proc::wheelrail::ContactGeometry;
    let row0 = &t.rows()[t.rows().len() / 2];
    format!(
        "λe(1..5 mm) {:.3} {:.3} {:.3} {:.3} {:.3} | 0.5..7 {:?} | max 0.5-mm jump {jump:.3} | contact at 0: {:.1} mm | Δr(8) {:.2}",
        c[1],
        c[3],
        c[5],
        c[7],
        c[9],
        c.iter()
            .map(|v| (v * 100.0).round() / 100.0)
            .collect::<Vec<_>>(),
        row0.wheel_contact_y_m[0] * 1e3,
        t.eval(0.008).delta_r_m() * 1e3
    )
}

fn conicity(w: &Profile, rail: &Profile) -> f64 {
    conicity_with(w, rail, &WheelsetParams::default())
}

/// The wheelset parameters of a shipped state file (the normal state: S1002 at gauge 1439 mm,
/// flange back 1360 mm; `WheelRailState::wheelset_params`).
fn params_of(name: &str) -> WheelsetParams {
    use vehicle_proc::wheelrail::states::WheelRailState;
    if name == "wheel_normal_0p10.prw" {
        WheelRailState::Normal.wheelset_params()
    } else {
        WheelsetParams::default()
    }
}

fn conicity_with(w: &Profile, rail: &Profile, params: &WheelsetParams) -> f64 {
    match ContactTable::build(w, rail, params) {
        Ok(t) => match equivalent_conicity(&t.delta_r(), 0.003) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("{e}");
                f64::NAN
            }
        },
        Err(e) => {
            eprintln!("{e}");
            f64::NAN
        }
    }
}

fn bisect(mut lo: f64, mut hi: f64, target: f64, f: impl Fn(f64) -> f64) -> (f64, f64) {
    let (flo, _fhi) = (f(lo) - target, f(hi) - target);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        let fm = f(mid) - target;
        if fm.abs() < 2e-4 {
            return (mid, fm + target);
        }
        if (fm < 0.0) == (flo < 0.0) {
            lo = mid
        } else {
            hi = mid
        }
    }
    let mid = 0.5 * (lo + hi);
    (mid, f(mid))
}

fn write_prw(path: &std::path::Path, p: &Profile, comment: &str) {
    let mut s = String::new();
    s.push_str(
        "! SIMPACK-format wheel profile written by vehicle-proc/examples/design_wheel_states.rs\n",
    );
    s.push_str(&format!("! {comment}\n! Derived from MBench_S1002_v3.prw (CONTACT testbank, Apache-2.0); see NOTICE.\n"));
    s.push_str("  header.begin\n    version = 1\n    type = 1\n  header.end\n  spline.begin\n");
    s.push_str(&format!("    comment = '{}'\n", p.name));
    s.push_str("    mirror.y = 1\n    mirror.z = 0\n    inversion = 1\n    units.len.f = +1.0e+03\n    units.ang.f = +1.0e+00\n    point.begin\n");
    for (y, z) in p.y_m.iter().zip(&p.z_m).rev() {
        s.push_str(&format!("{:.7e}\t{:.7e}\n", -y * 1e3, z * 1e3));
    }
    s.push_str("    point.end\n  spline.end\n");
    std::fs::write(path, s).unwrap();
}

fn main() {
    // The shipped data live in the vehicle-proc crate (this example is the orchestrator's because
    // it draws with `plot` and writes with the orchestrator's report writers).
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../vehicle-proc");
    let dir = dir.as_path();
    let data = dir.join("data");
    let s1002 = Profile::read_simpack(data.join("MBench_S1002_v3.prw")).unwrap();
    let rail = Profile::read_simpack(data.join("MBench_UIC60_v3.prr")).unwrap();
    if std::env::args().any(|a| a == "scan") {
        for t in [0.02, 0.03, 0.04, 0.05, 0.08, 0.1, 0.12] {
            println!("cone t {t}: {:.4}", conicity(&shape(&s1002, t, 0.0), &rail));
        }
        let args: Vec<f64> = std::env::args()
            .skip(2)
            .filter_map(|a| a.parse().ok())
            .collect();
        if std::env::args().any(|a| a == "band") {
            // band: grid over (y1, yp, y2, depth), best 15 by max |λe − 0.7| over 1–4 mm plus half
            // the largest 0.5-mm change; prints λe at 0.5 … 7.0 mm and, last, the largest Δr
            // step between table rows within |y| < 8 mm (mm)
            let mut res = Vec::new();
            let lists: Vec<Vec<f64>> = std::env::args()
                .skip(3)
                .map(|g| g.split(',').filter_map(|v| v.parse().ok()).collect())
                .collect();
            for &y1 in &lists[0] {
                for &yp in &lists[1] {
                    for &y2 in &lists[2] {
                        for &d in &lists[3] {
                            if yp <= y1 || yp >= y2 {
                                continue;
                            }
                            let w = band_worn(&s1002, d * 1e-3, y1 * 1e-3, yp * 1e-3, y2 * 1e-3);
                            let (cost, c) = curve_cost(&w, &rail);
                            res.push((cost, y1, yp, y2, d, c));
                        }
                    }
                }
            }
            res.sort_by(|a, b| a.0.total_cmp(&b.0));
            for r in res.iter().take(15) {
                println!(
                    "cost {:.3} y1 {} yp {} y2 {} d {}: {:?}",
                    r.0,
                    r.1,
                    r.2,
                    r.3,
                    r.4,
                    r.5.iter()
                        .map(|v| (v * 100.0).round() / 100.0)
                        .collect::<Vec<_>>()
                );
            }
            return;
        }
        if std::env::args().any(|a| a == "hollow") {
            // hollow <centre_mm> <width_mm> <depth_mm…>
            for &d in &args[2..] {
                let w = tread_hollow(&s1002, d * 1e-3, args[1] * 1e-3, args[0] * 1e-3);
                println!(
                    "hollow c {} w {} d {d}: {}",
                    args[0],
                    args[1],
                    curve_summary(&w, &rail)
                );
            }
            return;
        }
        if std::env::args().any(|a| a == "thick") {
            for &d in &args {
                let w = thick_flange(&s1002, d * 1e-3);
                let tab = ContactTable::build(&w, &rail, &WheelsetParams::default()).unwrap();
                use vehicle_proc::wheelrail::ContactGeometry;
                let dd: Vec<String> = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0]
                    .iter()
                    .map(|y| format!("{:.2}", tab.eval(y * 1e-3).delta_r_m() * 1e3))
                    .collect();
                let c =
                    vehicle_proc::wheelrail::conicity::equivalent_conicity(&tab.delta_r(), 0.003);
                println!("thick {d} mm: {c:?}  Δr(0.5,1,2,3,4,5 mm) = {:?}", dd);
            }
            return;
        }
        if std::env::args().any(|a| a == "worn") {
            for &d in &args[2..] {
                let w = hollow_worn(&s1002, d * 1e-3, args[0] * 1e-3, args[1] * 1e-3);
                let tab = ContactTable::build(&w, &rail, &WheelsetParams::default()).unwrap();
                use vehicle_proc::wheelrail::ContactGeometry;
                let dd: Vec<String> = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0]
                    .iter()
                    .map(|y| format!("{:.2}", tab.eval(y * 1e-3).delta_r_m() * 1e3))
                    .collect();
                println!(
                    "worn {d} mm: {:.4}  Δr(0.5,1,2,3,4,5 mm) = {:?}",
                    conicity(&w, &rail),
                    dd
                );
            }
            return;
        }
        for &t in &args[..1] {
            for &k in &args[1..] {
                let w = shape(&s1002, t, k);
                let tab = ContactTable::build(&w, &rail, &WheelsetParams::default()).unwrap();
                use vehicle_proc::wheelrail::ContactGeometry;
                let d: Vec<String> = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0]
                    .iter()
                    .map(|y| format!("{:.2}", tab.eval(y * 1e-3).delta_r_m() * 1e3))
                    .collect();
                println!(
                    "t {t} hollow {k}: {:.4}  Δr(0.5,1,2,3,4,5 mm) = {:?}",
                    conicity(&w, &rail),
                    d
                );
            }
        }
        return;
    }
    let out = dir.join("data");
    if std::env::args().any(|a| a == "curves") {
        write_curves(&out, &rail);
        return;
    }
    if std::env::args().any(|a| a == "table") {
        table_and_figure(&out, &s1002, &rail);
        return;
    }
    let (t_low, c_low) = bisect(0.02, 0.06, 0.04, |t| {
        conicity(&shape(&s1002, t, 0.0), &rail)
    });
    // Normal: the S1002 itself, a real profile pair at the state's gauge and flange
    // back (no construction).
    let c_nor = conicity_with(&s1002, &rail, &params_of("wheel_normal_0p10.prw"));
    let high = band_worn(
        &s1002,
        HIGH_DEPTH_M,
        HIGH_BAND_START_M,
        HIGH_DEEPEST_M,
        HIGH_BAND_END_M,
    );
    let c_high = conicity(&high, &rail);
    for (name, p, c) in [
        ("wheel_low_0p04.prw", shape(&s1002, t_low, 0.0), c_low),
        (
            "wheel_normal_0p10.prw",
            {
                let mut p = s1002.clone();
                p.name = "MBench_S1002_v3.prw, unmodified".into();
                p
            },
            c_nor,
        ),
        ("wheel_high_0p70.prw", high, c_high),
    ] {
        println!("{name}: {} → conicity(3 mm) = {c:.4}", p.name);
        write_prw(&out.join(name), &p, &{
            let w = params_of(name);
            format!(
                "{}; EN 15302 conicity at 3 mm on MBench UIC60 1:40, gauge {:.0}, flange back {:.0}, r0 625 mm: {c:.4}",
                p.name,
                w.track_gauge_m * 1e3,
                w.flange_back_m * 1e3
            )
        });
    }
    write_curves(&out, &rail);
}

/// Writes `<stem>_contact.csv`, `<stem>_conicity.csv` and their `.meta.json` sidecars for the
/// shipped files (re-read).
fn write_curves(out: &std::path::Path, rail: &Profile) {
    use orchestrator::reports::wheelrail::*;
    use vehicle_proc::wheelrail::conicity::standard_amplitudes_m;
    for name in [
        "wheel_low_0p04.prw",
        "wheel_normal_0p10.prw",
        "wheel_high_0p70.prw",
    ] {
        let mut w = Profile::read_simpack(out.join(name)).unwrap();
        w.name = name.to_string();
        let mut rail = rail.clone();
        rail.name = "MBench_UIC60_v3.prr".into();
        let t = ContactTable::build(&w, &rail, &params_of(name)).unwrap();
        let tmp = std::env::temp_dir().join(format!("design-{name}"));
        write_conicity(&tmp, ConicitySource::Table(&t), &standard_amplitudes_m()).unwrap();
        let stem = name.trim_end_matches(".prw");
        std::fs::copy(
            tmp.join("contact.csv"),
            out.join(format!("{stem}_contact.csv")),
        )
        .unwrap();
        std::fs::copy(
            tmp.join("conicity.csv"),
            out.join(format!("{stem}_conicity.csv")),
        )
        .unwrap();
        std::fs::copy(
            tmp.join("contact.meta.json"),
            out.join(format!("{stem}_contact.meta.json")),
        )
        .unwrap();
        std::fs::copy(
            tmp.join("conicity.meta.json"),
            out.join(format!("{stem}_conicity.meta.json")),
        )
        .unwrap();
        println!("{name}: plots in {}", tmp.display());
    }
}

/// Prints EN 15302 λe of the three shipped wheels at 1–5 mm (and every 0.5 mm to 7.5 mm) and
/// draws `docs/wheel_rail_states_conicity.png`: conicity vs amplitude, Δr(y), and the high
/// wheel's profile against the S1002 it was worn from.
fn table_and_figure(out: &std::path::Path, s1002: &Profile, rail: &Profile) {
    use plot::{Figure, Series, draw_grid};
    let mut con = Vec::new();
    let mut drs = Vec::new();
    println!(
        "| state | file | 1 mm | 2 mm | 3 mm | 4 mm | 5 mm |\n| --- | --- | --- | --- | --- | --- | --- |"
    );
    for (label, name) in [
        ("low", "wheel_low_0p04.prw"),
        ("normal", "wheel_normal_0p10.prw"),
        ("high", "wheel_high_0p70.prw"),
    ] {
        let w = Profile::read_simpack(out.join(name)).unwrap();
        let t = ContactTable::build(&w, rail, &params_of(name)).unwrap();
        let dr = t.delta_r();
        let at = |a_mm: f64| equivalent_conicity(&dr, a_mm * 1e-3).unwrap();
        println!(
            "| {label} | `{name}` | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
            at(1.0),
            at(2.0),
            at(3.0),
            at(4.0),
            at(5.0)
        );
        let half: Vec<String> = (1..=15)
            .map(|i| format!("{:.3}", at(i as f64 * 0.5)))
            .collect();
        eprintln!("{label}: λe at 0.5, 1.0 … 7.5 mm: {}", half.join(" "));
        let pts: Vec<(f64, f64)> = (5..=75)
            .map(|i| (i as f64 * 0.1, at(i as f64 * 0.1)))
            .collect();
        con.push(Series::line(format!("{label} ({name})"), pts));
        drs.push(Series::line(
            label.to_string(),
            dr.y_m
                .iter()
                .zip(&dr.delta_r_m)
                .map(|(y, v)| (y * 1e3, v * 1e3))
                .collect(),
        ));
    }
    let high = Profile::read_simpack(out.join("wheel_high_0p70.prw")).unwrap();
    let prof = |p: &Profile| -> Vec<(f64, f64)> {
        p.y_m
            .iter()
            .zip(&p.z_m)
            .filter(|(y, _)| **y > -0.06 && **y < 0.06)
            .map(|(y, z)| (y * 1e3, z * 1e3))
            .collect()
    };
    // the shipped file has z(0) = 0; shift it back by its offset on the unworn flange (y < −48 mm)
    let off = high.z_at(-0.055) - s1002.z_at(-0.055);
    let high_on_s1002: Vec<(f64, f64)> = prof(&high)
        .into_iter()
        .map(|(y, z)| (y, z - off * 1e3))
        .collect();
    let panels = vec![
        (
            Figure::new(
                "EN 15302 conicity (UIC60 1:40, flange back 1353)",
                "wheelset amplitude ŷ (mm)",
                "tan γe (–)",
            ),
            con,
        ),
        (
            Figure::new(
                "Rolling-radius difference",
                "wheelset lateral displacement y (mm)",
                "Δr = r_L − r_R (mm)",
            ),
            drs,
        ),
        (
            Figure::new(
                "High state: worn S1002 (ASSUMED shape)",
                "y on the wheel profile, toward the field side (mm)",
                "radius increase z (mm)",
            ),
            vec![
                Series::line("S1002 (Manchester benchmark)", prof(s1002)),
                Series::line("wheel_high_0p70.prw (aligned on the flange)", high_on_s1002),
            ],
        ),
    ];
    let png = out.join("../../docs/wheel_rail_states_conicity.png");
    draw_grid(&png, 1800, 600, 3, &panels).unwrap();
    eprintln!("wrote {}", png.display());
}
