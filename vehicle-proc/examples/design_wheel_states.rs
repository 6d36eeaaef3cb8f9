//! Designs the three wheel profiles of SPEC §3 (EN 15302 conicity 0.04, 0.10, 0.70 at 3 mm on
//! the 1:40 UIC60 rail, gauge 1435 mm, flange back 1353 mm, r0 = 0.625 m) from the S1002
//! wheel of the Manchester benchmark, and writes them to `vehicle-proc/data/`.
//!
//! Low and normal (profile coordinates, y toward the field side, z = radius increase): the
//! S1002 flange and flange root are kept for y ≤ y_b, where y_b is the point at which the
//! S1002 tread slope equals the taper t; beyond it the tread is a cone of taper t (the
//! `shape` family also allows a hollow parabola, which the scans showed to give negative
//! centre conicity at this flange back, so it is not used). The joint is C¹. High: the S1002
//! with its flange moved toward the tread (`thick_flange`): realistic hollow tread wear
//! (`hollow_worn`, up to 4 mm) reached only about 0.41 at 3 mm with the 1353 mm flange back.
//! Every profile is shifted so that z(0) = 0 (the nominal radius at the tread datum).
//! Scans: `… -- scan <taper> <1/R…>`, `… -- scan worn <y1_mm> <y2_mm> <depth_mm…>`,
//! `… -- scan thick <shift_mm…>`; `… -- curves` rewrites only the CSV curves.
//! Run: `cargo run --release -p vehicle-proc --example design_wheel_states [scan]`.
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
    let pts: Vec<(f64, f64)> = p.y_m.iter().zip(&p.z_m).map(|(&y, &z)| (y, z - z0)).collect();
    Profile::from_points(format!("S1002-based taper {taper:.5} hollow 1/R {hollow_curv_1_per_m:.4} 1/m"), ProfileKind::Wheel, &pts).unwrap()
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
            let b = if y > y1 && y < y2 { (std::f64::consts::PI * (y - y1) / (y2 - y1)).sin().powi(2) } else { 0.0 };
            (y, z - depth_m * b)
        })
        .collect();
    let p = Profile::from_points("tmp", ProfileKind::Wheel, &pts).unwrap();
    let z0 = p.z_at(0.0);
    let pts: Vec<(f64, f64)> = p.y_m.iter().zip(&p.z_m).map(|(&y, &z)| (y, z - z0)).collect();
    Profile::from_points(format!("S1002 with hollow tread wear {:.4} mm (band {:.1}..{:.1} mm)", depth_m * 1e3, y1 * 1e3, y2 * 1e3), ProfileKind::Wheel, &pts).unwrap()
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
    let pts: Vec<(f64, f64)> = p.y_m.iter().zip(&p.z_m).map(|(&y, &z)| (y, z - z0)).collect();
    Profile::from_points(format!("S1002 with flange moved {:.4} mm toward the tread", shift_m * 1e3), ProfileKind::Wheel, &pts).unwrap()
}

fn conicity(w: &Profile, rail: &Profile) -> f64 {
    match ContactTable::build(w, rail, &WheelsetParams::default()) {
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
        if (fm < 0.0) == (flo < 0.0) { lo = mid } else { hi = mid }
    }
    let mid = 0.5 * (lo + hi);
    (mid, f(mid))
}

fn write_prw(path: &std::path::Path, p: &Profile, comment: &str) {
    let mut s = String::new();
    s.push_str("! SIMPACK-format wheel profile written by vehicle-proc/examples/design_wheel_states.rs\n");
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
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = dir.join("data");
    let s1002 = Profile::read_simpack(data.join("MBench_S1002_v3.prw")).unwrap();
    let rail = Profile::read_simpack(data.join("MBench_UIC60_v3.prr")).unwrap();
    if std::env::args().any(|a| a == "scan") {
        for t in [0.02, 0.03, 0.04, 0.05, 0.08, 0.1, 0.12] {
            println!("cone t {t}: {:.4}", conicity(&shape(&s1002, t, 0.0), &rail));
        }
        let args: Vec<f64> = std::env::args().skip(2).filter_map(|a| a.parse().ok()).collect();
        if std::env::args().any(|a| a == "thick") {
            for &d in &args {
                let w = thick_flange(&s1002, d * 1e-3);
                let tab = ContactTable::build(&w, &rail, &WheelsetParams::default()).unwrap();
                use vehicle_proc::wheelrail::ContactGeometry;
                let dd: Vec<String> = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0].iter().map(|y| format!("{:.2}", tab.eval(y * 1e-3).delta_r_m() * 1e3)).collect();
                let c = vehicle_proc::wheelrail::conicity::equivalent_conicity(&tab.delta_r(), 0.003);
                println!("thick {d} mm: {c:?}  Δr(0.5,1,2,3,4,5 mm) = {:?}", dd);
            }
            return;
        }
        if std::env::args().any(|a| a == "worn") {
            for &d in &args[2..] {
                let w = hollow_worn(&s1002, d * 1e-3, args[0] * 1e-3, args[1] * 1e-3);
                let tab = ContactTable::build(&w, &rail, &WheelsetParams::default()).unwrap();
                use vehicle_proc::wheelrail::ContactGeometry;
                let dd: Vec<String> = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0].iter().map(|y| format!("{:.2}", tab.eval(y * 1e-3).delta_r_m() * 1e3)).collect();
                println!("worn {d} mm: {:.4}  Δr(0.5,1,2,3,4,5 mm) = {:?}", conicity(&w, &rail), dd);
            }
            return;
        }
        for &t in &args[..1] {
            for &k in &args[1..] {
                let w = shape(&s1002, t, k);
                let tab = ContactTable::build(&w, &rail, &WheelsetParams::default()).unwrap();
                use vehicle_proc::wheelrail::ContactGeometry;
                let d: Vec<String> = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0].iter().map(|y| format!("{:.2}", tab.eval(y * 1e-3).delta_r_m() * 1e3)).collect();
                println!("t {t} hollow {k}: {:.4}  Δr(0.5,1,2,3,4,5 mm) = {:?}", conicity(&w, &rail), d);
            }
        }
        return;
    }
    let out = dir.join("data");
    if std::env::args().any(|a| a == "curves") {
        write_curves(&out, &rail);
        return;
    }
    let (t_low, c_low) = bisect(0.02, 0.06, 0.04, |t| conicity(&shape(&s1002, t, 0.0), &rail));
    let (t_nor, c_nor) = bisect(0.06, 0.14, 0.10, |t| conicity(&shape(&s1002, t, 0.0), &rail));
    let (d_high, c_high) = bisect(5.5e-3, 6.5e-3, 0.70, |d| conicity(&thick_flange(&s1002, d), &rail));
    for (name, p, c) in [
        ("wheel_low_0p04.prw", shape(&s1002, t_low, 0.0), c_low),
        ("wheel_normal_0p10.prw", shape(&s1002, t_nor, 0.0), c_nor),
        ("wheel_high_0p70.prw", thick_flange(&s1002, d_high), c_high),
    ] {
        println!("{name}: {} → conicity(3 mm) = {c:.4}", p.name);
        write_prw(&out.join(name), &p, &format!("{}; EN 15302 conicity at 3 mm on MBench UIC60 1:40, gauge 1435, flange back 1353, r0 625 mm: {c:.4}", p.name));
    }
    write_curves(&out, &rail);
}

/// Writes `<stem>_contact.csv`, `<stem>_conicity.csv` and their `.meta.json` sidecars for the
/// shipped files (re-read).
fn write_curves(out: &std::path::Path, rail: &Profile) {
    use vehicle_proc::wheelrail::{conicity::standard_amplitudes_m, report::*};
    for name in ["wheel_low_0p04.prw", "wheel_normal_0p10.prw", "wheel_high_0p70.prw"] {
        let mut w = Profile::read_simpack(out.join(name)).unwrap();
        w.name = name.to_string();
        let mut rail = rail.clone();
        rail.name = "MBench_UIC60_v3.prr".into();
        let t = ContactTable::build(&w, &rail, &WheelsetParams::default()).unwrap();
        let tmp = std::env::temp_dir().join(format!("design-{name}"));
        write_conicity(&tmp, ConicitySource::Table(&t), &standard_amplitudes_m()).unwrap();
        let stem = name.trim_end_matches(".prw");
        std::fs::copy(tmp.join("contact.csv"), out.join(format!("{stem}_contact.csv"))).unwrap();
        std::fs::copy(tmp.join("conicity.csv"), out.join(format!("{stem}_conicity.csv"))).unwrap();
        std::fs::copy(tmp.join("contact.meta.json"), out.join(format!("{stem}_contact.meta.json"))).unwrap();
        std::fs::copy(tmp.join("conicity.meta.json"), out.join(format!("{stem}_conicity.meta.json"))).unwrap();
        println!("{name}: plots in {}", tmp.display());
    }
}
