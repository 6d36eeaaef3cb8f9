//! Output writers for the `orchestrator conicity` and `orchestrator irregularity` commands: the
//! CSV files, their JSON sidecars and the plots of the wheel–rail tools, computed by
//! `vehicle_proc::wheelrail` (which writes nothing itself). Every file is written under a
//! temporary name and renamed when complete (`outfile::write_atomic` for the text files,
//! `outfile::write_through_partial` for the PNGs), so a reader never sees a half-written file.

use cosim::outfile::{write_atomic, write_through_partial};
use plot::{Figure, Series, draw_grid};
use std::fmt::Write as _;
use std::path::Path;
use vehicle_proc::wheelrail::conicity::{DeltaR, conicity_curve};
use vehicle_proc::wheelrail::contact::{ContactRow, ContactTable};
use vehicle_proc::wheelrail::irregularity::{
    Component, Irregularity, IrregularityError, IrregularityParams, Spectrum, welch_psd,
};

/// Errors of writing a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be written (the message names it and gives the cause).
    #[error(transparent)]
    Write(#[from] cosim::outfile::WriteError),
    /// The output directory could not be created.
    #[error("cannot write {}: {source}", dir.display())]
    CreateDir {
        dir: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Irregularity(#[from] IrregularityError),
}

fn write(path: &Path, text: &str) -> Result<(), ReportError> {
    Ok(write_atomic(path, text.as_bytes())?)
}

/// Draws `panels` into the PNG `path` through its temporary name.
fn draw_png(
    path: &Path,
    width: u32,
    height: u32,
    columns: usize,
    panels: &[(Figure, Vec<Series>)],
) -> Result<(), ReportError> {
    Ok(write_through_partial(path, |p| {
        draw_grid(p, width, height, columns, panels)
    })?)
}

/// The sidecar of a CSV file: `<stem>.meta.json` beside `csv` (`conicity.csv` →
/// `conicity.meta.json`). The CSV files keep one plain header line with the units in the column
/// names, so that every CSV reader (Python's `csv`, `pandas.read_csv` defaults) gets typed
/// columns; what the file is, its parameters and its columns' meaning go in the sidecar.
pub fn meta_path(csv: &Path) -> std::path::PathBuf {
    let stem = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    csv.with_file_name(format!("{stem}.meta.json"))
}

/// Writes `text` to `csv` and `meta` (a JSON object) to its sidecar [`meta_path`].
fn write_csv(csv: &Path, text: &str, meta: &serde_json::Value) -> Result<(), ReportError> {
    debug_assert!(!text.starts_with('#'), "CSV files carry no comment lines");
    write(csv, text)?;
    let json = serde_json::to_string_pretty(meta).unwrap_or_default();
    write(&meta_path(csv), &(json + "\n"))
}

fn mkdir(dir: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir {
        dir: dir.to_path_buf(),
        source,
    })
}

/// What the conicity report is computed from.
#[derive(Debug, Clone, Copy)]
pub enum ConicitySource<'a> {
    /// A contact table from a wheel/rail profile pair (full `contact.csv`, profile plots).
    Table(&'a ContactTable),
    /// A Δr(y) function only (`contact.csv` has `y_mm, delta_r_mm`).
    DeltaR(&'a DeltaR),
}

/// Writes `contact.csv`, `conicity.csv`, `profiles.png` (table source only) and
/// `delta_r_conicity.png` into `dir`; returns the conicity curve (None where the orbit leaves
/// the tabulated range).
pub fn write_conicity(
    dir: &Path,
    source: ConicitySource<'_>,
    amplitudes_m: &[f64],
) -> Result<Vec<(f64, Option<f64>)>, ReportError> {
    mkdir(dir)?;
    let dr = match source {
        ConicitySource::Table(t) => t.delta_r(),
        ConicitySource::DeltaR(d) => d.clone(),
    };
    let mut csv = String::new();
    let contact_meta = match source {
        ConicitySource::Table(t) => {
            let p = t.params;
            csv.push_str("y_mm,delta_r_mm,contact_angle_left_rad,contact_angle_right_rad,rolling_radius_left_mm,rolling_radius_right_mm,contact_y_left_mm,contact_y_right_mm,contact_track_y_left_mm,contact_track_y_right_mm,roll_rad,centre_rise_mm,hertz_a_left_mm_per_n13,hertz_b_left_mm_per_n13,hertz_a_right_mm_per_n13,hertz_b_right_mm_per_n13,second_gap_left_mm,second_gap_right_mm\n");
            for r in t.rows() {
                let g = &r.geometry;
                let sg = |v: f64| {
                    if v.is_finite() {
                        format!("{:.6}", v * 1e3)
                    } else {
                        "-1".into()
                    }
                };
                let _ = writeln!(
                    csv,
                    "{:.4},{:.6},{:.6},{:.6},{:.5},{:.5},{:.4},{:.4},{:.4},{:.4},{:.7},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{},{}",
                    r.y_m * 1e3,
                    g.delta_r_m() * 1e3,
                    g.left.contact_angle_rad,
                    g.right.contact_angle_rad,
                    g.left.rolling_radius_m * 1e3,
                    g.right.rolling_radius_m * 1e3,
                    g.left.contact_y_on_wheel_m * 1e3,
                    g.right.contact_y_on_wheel_m * 1e3,
                    g.left.contact_y_m * 1e3,
                    g.right.contact_y_m * 1e3,
                    g.roll_rad,
                    g.centre_rise_m * 1e3,
                    g.left.hertz_a_per_n13_m * 1e3,
                    g.left.hertz_b_per_n13_m * 1e3,
                    g.right.hertz_a_per_n13_m * 1e3,
                    g.right.hertz_b_per_n13_m * 1e3,
                    sg(r.second_gap_m[0]),
                    sg(r.second_gap_m[1]),
                );
            }
            serde_json::json!({
                "description": "wheel–rail contact geometry of a wheelset (both wheels) against its lateral displacement",
                "wheel_profile": t.profiles[0].name,
                "rail_profile": t.profiles[2].name,
                "track_gauge_mm": p.track_gauge_m * 1e3,
                "flange_back_mm": p.flange_back_m * 1e3,
                "nominal_radius_mm": p.nominal_radius_m * 1e3,
                "columns": {
                    "y_mm": "wheelset lateral displacement (left positive)",
                    "delta_r_mm": "rolling-radius difference r_L − r_R",
                    "contact_angle_*_rad": "contact angle of the left/right wheel",
                    "rolling_radius_*_mm": "rolling radius of the left/right wheel",
                    "contact_y_*_mm": "contact point on the wheel profile, in the profile file's coordinates",
                    "contact_track_y_*_mm": "contact point in the track frame",
                    "roll_rad": "wheelset roll angle",
                    "centre_rise_mm": "rise of the wheelset centre",
                    "hertz_*_mm_per_n13": "Hertz contact-ellipse semi-axes a, b for a normal force of 1 N (scale with N^(1/3))",
                    "second_gap_*_mm": "gap at the secondary contact candidate (0 = two-point contact, -1 = no candidate)"
                }
            })
        }
        ConicitySource::DeltaR(d) => {
            csv.push_str("y_mm,delta_r_mm\n");
            for (y, v) in d.y_m.iter().zip(&d.delta_r_m) {
                let _ = writeln!(csv, "{:.4},{:.6}", y * 1e3, v * 1e3);
            }
            serde_json::json!({
                "description": "rolling-radius difference as given (the --delta-r input)",
                "columns": { "y_mm": "wheelset lateral displacement (left positive)", "delta_r_mm": "rolling-radius difference r_L − r_R" }
            })
        }
    };
    write_csv(&dir.join("contact.csv"), &csv, &contact_meta)?;
    let curve = conicity_curve(&dr, amplitudes_m);
    let skipped: Vec<f64> = curve
        .iter()
        .filter(|(_, v)| v.is_none())
        .map(|(a, _)| (a * 1e4).round() / 10.0)
        .collect();
    let conicity_meta = serde_json::json!({
        "description": "EN 15302 equivalent conicity (Annex B, nonlinear kinematic equation)",
        "omitted_amplitudes_mm": skipped,
        "omitted_reason": "the wheelset orbit leaves the tabulated Δr range",
        "columns": {
            "amplitude_mm": "wheelset amplitude, half the peak-to-peak lateral displacement",
            "conicity": "equivalent conicity tan γe (dimensionless)"
        }
    });
    let mut c = String::from("amplitude_mm,conicity\n");
    for (a, v) in &curve {
        if let Some(v) = v {
            let _ = writeln!(c, "{:.3},{:.5}", a * 1e3, v);
        }
    }
    write_csv(&dir.join("conicity.csv"), &c, &conicity_meta)?;
    let dr_pts: Vec<(f64, f64)> = dr
        .y_m
        .iter()
        .zip(&dr.delta_r_m)
        .map(|(y, v)| (y * 1e3, v * 1e3))
        .collect();
    let con_pts: Vec<(f64, f64)> = curve
        .iter()
        .filter_map(|(a, v)| v.map(|v| (a * 1e3, v)))
        .collect();
    let mut panels = vec![(
        Figure::new(
            "Rolling-radius difference",
            "wheelset lateral displacement y (mm)",
            "Δr = r_L − r_R (mm)",
        ),
        vec![Series::line("Δr(y)", dr_pts)],
    )];
    if !con_pts.is_empty() {
        panels.push((
            Figure::new(
                "Equivalent conicity (EN 15302)",
                "wheelset amplitude (mm)",
                "tan γe (–)",
            ),
            vec![Series::line_points("tan γe", con_pts)],
        ));
    }
    draw_png(&dir.join("delta_r_conicity.png"), 1400, 600, 2, &panels)?;
    if let ConicitySource::Table(t) = source {
        // wheel and rail profiles (left side, track frame at y = 0) with contact points
        let (ylo, yhi) = t.y_range_m();
        let rows = t.rows();
        let pick: Vec<&ContactRow> = rows
            .iter()
            .filter(|r| {
                ((r.y_m * 1e3).round() - r.y_m * 1e3).abs() < 1e-6 && r.y_m >= ylo && r.y_m <= yhi
            })
            .collect();
        let w = &t.profiles[0];
        let r = &t.profiles[2];
        let wheel: Vec<(f64, f64)> = w
            .y_m
            .iter()
            .zip(&w.z_m)
            .map(|(y, z)| (y * 1e3, z * 1e3))
            .collect();
        let rail: Vec<(f64, f64)> = r
            .y_m
            .iter()
            .zip(&r.z_m)
            .map(|(y, z)| (y * 1e3, -z * 1e3))
            .collect();
        let wc: Vec<(f64, f64)> = pick
            .iter()
            .map(|row| {
                (
                    row.wheel_contact_y_m[0] * 1e3,
                    w.z_at(row.wheel_contact_y_m[0]) * 1e3,
                )
            })
            .collect();
        let rc: Vec<(f64, f64)> = pick
            .iter()
            .map(|row| {
                (
                    row.rail_contact_y_m[0] * 1e3,
                    -r.z_at(row.rail_contact_y_m[0]) * 1e3,
                )
            })
            .collect();
        let panels = vec![
            (
                Figure::new(
                    "Wheel profile with left-wheel contact points (y = −12…12 mm, 1 mm steps)",
                    "y on the wheel profile, toward the field side (mm)",
                    "radius increase z (mm)",
                )
                .equal_aspect(),
                vec![
                    Series::line(w.name.clone(), wheel),
                    Series::points("contact points", wc),
                ],
            ),
            (
                Figure::new(
                    "Rail profile with left-rail contact points",
                    "y on the rail profile, toward the field side (mm)",
                    "height (mm)",
                )
                .equal_aspect(),
                vec![
                    Series::line(r.name.clone(), rail),
                    Series::points("contact points", rc),
                ],
            ),
        ];
        draw_png(&dir.join("profiles.png"), 1400, 600, 2, &panels)?;
    }
    Ok(curve)
}

/// Synthesises irregularities from `spectrum` over `length_m` with `seed` and the wavelength
/// band `band_m` = (shortest, longest) wavelength, and writes `irregularity.csv` (by distance),
/// `psd.csv` (Welch estimate beside the target, one-sided, m²/(1/m)) and `psd.png` (log–log).
pub fn write_irregularity(
    dir: &Path,
    spectrum: Spectrum,
    length_m: f64,
    seed: u64,
    band_m: (f64, f64),
) -> Result<Irregularity, ReportError> {
    let p = IrregularityParams {
        spectrum,
        length_m,
        seed,
        min_wavelength_m: band_m.0,
        max_wavelength_m: band_m.1,
        ..IrregularityParams::default()
    };
    let irr = Irregularity::synthesize(&p)?;
    write_irregularity_of(dir, &irr, &p)?;
    Ok(irr)
}

/// Writes the files of [`write_irregularity`] for a given realisation and its parameters.
pub fn write_irregularity_of(
    dir: &Path,
    irr: &Irregularity,
    p: &IrregularityParams,
) -> Result<(), ReportError> {
    mkdir(dir)?;
    let rms = irr.rms_m();
    let (f0, f1) = (1.0 / p.max_wavelength_m, 1.0 / p.min_wavelength_m);
    let target_rms: Vec<f64> = Component::ALL
        .iter()
        .map(|&c| p.spectrum.band_variance_m2(c, f0, f1, p.half_base_m).sqrt())
        .collect();
    let realisation = serde_json::json!({
        "spectrum": format!("{:?}", p.spectrum),
        "seed": p.seed,
        "min_wavelength_m": p.min_wavelength_m,
        "max_wavelength_m": p.max_wavelength_m,
        "step_m": p.step_m,
        "rms_mm": { "alignment": rms[0] * 1e3, "vertical": rms[1] * 1e3, "cross_level": rms[2] * 1e3, "gauge": rms[3] * 1e3 },
        "target_rms_mm": { "alignment": target_rms[0] * 1e3, "vertical": target_rms[1] * 1e3, "cross_level": target_rms[2] * 1e3, "gauge": target_rms[3] * 1e3 },
        "target_rms_definition": "√∫G df over the wavelength band"
    });
    let irr_meta = serde_json::json!({
        "description": "synthesised track irregularities by distance along the track",
        "realisation": realisation,
        "columns": {
            "s_m": "distance along the track",
            "alignment_mm": "lateral alignment",
            "vertical_mm": "vertical profile",
            "cross_level_mm": "cross level, left minus right rail height",
            "gauge_mm": "gauge deviation"
        }
    });
    write_csv(&dir.join("irregularity.csv"), &irr.to_csv(), &irr_meta)?;
    let seg = (irr.len() / 4).max(64);
    let est: Vec<Vec<(f64, f64)>> = (0..4)
        .map(|c| welch_psd(&irr.values_m[c], irr.step_m, seg))
        .collect();
    let psd_meta = serde_json::json!({
        "description": "one-sided PSD G(f) of the realisation (Welch estimate) beside the target spectrum; cross level as left-minus-right height",
        "welch": { "window": "Hann", "segment_samples": seg, "overlap": 0.5 },
        "realisation": realisation,
        "columns": {
            "f_1_per_m": "spatial frequency",
            "*_est_m2_per_1_per_m": "Welch estimate of the realisation, m²/(1/m)",
            "*_target_m2_per_1_per_m": "target spectrum, m²/(1/m)"
        }
    });
    let mut csv = String::from(
        "f_1_per_m,alignment_est_m2_per_1_per_m,alignment_target_m2_per_1_per_m,vertical_est_m2_per_1_per_m,vertical_target_m2_per_1_per_m,cross_level_est_m2_per_1_per_m,cross_level_target_m2_per_1_per_m,gauge_est_m2_per_1_per_m,gauge_target_m2_per_1_per_m\n",
    );
    for (k, &(f, _)) in est[0].iter().enumerate() {
        let _ = write!(csv, "{f:.6}");
        for (c, comp) in Component::ALL.iter().enumerate() {
            let _ = write!(
                csv,
                ",{:.6e},{:.6e}",
                est[c][k].1,
                p.spectrum.psd_m2_per_inv_m(*comp, f, p.half_base_m)
            );
        }
        csv.push('\n');
    }
    write_csv(&dir.join("psd.csv"), &csv, &psd_meta)?;
    let panels: Vec<(Figure, Vec<Series>)> = Component::ALL
        .iter()
        .enumerate()
        .map(|(c, comp)| {
            let e: Vec<(f64, f64)> = est[c]
                .iter()
                .filter(|(f, g)| *f >= f0 && *f <= f1 && *g > 0.0)
                .copied()
                .collect();
            let tgt: Vec<(f64, f64)> = (0..200)
                .map(|i| f0 * (f1 / f0).powf(i as f64 / 199.0))
                .map(|f| (f, p.spectrum.psd_m2_per_inv_m(*comp, f, p.half_base_m)))
                .collect();
            let (gmin, gmax) = tgt
                .iter()
                .fold((f64::MAX, 0.0_f64), |a, &(_, g)| (a.0.min(g), a.1.max(g)));
            (
                Figure::new(
                    format!("{} PSD", comp.name()),
                    "spatial frequency f (1/m)",
                    "G(f) (m²/(1/m))",
                )
                .log_x()
                .log_y()
                .x_range(f0, f1)
                .y_range(gmin / 10.0, gmax * 10.0),
                vec![
                    Series::line("realisation (Welch)", e),
                    Series::line(format!("{:?} target", p.spectrum), tgt),
                ],
            )
        })
        .collect();
    draw_png(&dir.join("psd.png"), 1400, 1000, 2, &panels)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use vehicle_proc::wheelrail::conicity::standard_amplitudes_m;

    fn meta(csv: &Path) -> serde_json::Value {
        let p = meta_path(csv);
        serde_json::from_str(
            &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
        )
        .unwrap()
    }

    /// The writers produce the documented files with the documented columns: plain CSV (one
    /// header line, units in the names, numbers only) and the metadata in `<stem>.meta.json`.
    /// Validated against the writers' documented layout; the Δr input is a cone of conicity 0.1
    /// (closed form: tan γe = 0.1 at every amplitude inside the table). No temporary
    /// (`.partial`) file is left behind.
    #[test]
    fn writes_conicity_and_irregularity_reports() {
        let dir = std::env::temp_dir().join(format!("wheelrail-report-{}", std::process::id()));
        let y: Vec<f64> = (-70..=70).map(|i| i as f64 * 1e-4).collect();
        let dr = DeltaR {
            delta_r_m: y.iter().map(|&v| 0.2 * v).collect(),
            y_m: y,
        };
        let curve = write_conicity(
            &dir.join("c"),
            ConicitySource::DeltaR(&dr),
            &standard_amplitudes_m(),
        )
        .unwrap();
        assert!((curve[20].1.unwrap() - 0.1).abs() < 1e-6);
        assert!(curve.last().unwrap().1.is_none());
        let c = std::fs::read_to_string(dir.join("c/conicity.csv")).unwrap();
        assert!(
            c.starts_with("amplitude_mm,conicity\n1.000,0.10000\n")
                && c.contains("\n3.000,0.10000\n"),
            "{c}"
        );
        // The amplitudes whose orbit leaves the ±7 mm table are named in the sidecar, not the CSV.
        let m = meta(&dir.join("c/conicity.csv"));
        let omitted: Vec<f64> = m["omitted_amplitudes_mm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(
            omitted.len(),
            curve.iter().filter(|(_, v)| v.is_none()).count()
        );
        assert!(omitted.contains(&7.5), "{omitted:?}");
        let t = vehicle_proc::wheelrail::states::contact_table(
            vehicle_proc::wheelrail::states::WheelRailState::Normal,
        );
        write_conicity(
            &dir.join("t"),
            ConicitySource::Table(&t),
            &standard_amplitudes_m(),
        )
        .unwrap();
        let contact = std::fs::read_to_string(dir.join("t/contact.csv")).unwrap();
        assert_eq!(
            meta(&dir.join("t/contact.csv"))["wheel_profile"],
            "wheel_normal_0p10.prw"
        );
        assert!(contact.starts_with("y_mm,delta_r_mm,contact_angle_left_rad,contact_angle_right_rad,rolling_radius_left_mm,rolling_radius_right_mm,contact_y_left_mm,contact_y_right_mm"));
        for f in ["profiles.png", "delta_r_conicity.png"] {
            assert!(std::fs::metadata(dir.join("t").join(f)).unwrap().len() > 1000);
        }
        let irr =
            write_irregularity(&dir.join("i"), Spectrum::Tbt3352, 400.0, 5, (2.0, 200.0)).unwrap();
        assert_eq!(irr.len(), 1600);
        let csv = std::fs::read_to_string(dir.join("i/irregularity.csv")).unwrap();
        assert!(csv.starts_with("s_m,alignment_mm,vertical_mm,cross_level_mm,gauge_mm\n"));
        assert_eq!(
            meta(&dir.join("i/irregularity.csv"))["realisation"]["seed"],
            5
        );
        let psd = std::fs::read_to_string(dir.join("i/psd.csv")).unwrap();
        assert!(
            psd.starts_with(
                "f_1_per_m,alignment_est_m2_per_1_per_m,alignment_target_m2_per_1_per_m,"
            ),
            "{}",
            psd.lines().next().unwrap()
        );
        assert_eq!(
            meta(&dir.join("i/psd.csv"))["welch"]["segment_samples"],
            400
        );
        // Every CSV is one header line and numeric rows: no comment line anywhere.
        for f in [
            "c/contact.csv",
            "c/conicity.csv",
            "t/contact.csv",
            "t/conicity.csv",
            "i/irregularity.csv",
            "i/psd.csv",
        ] {
            let text = std::fs::read_to_string(dir.join(f)).unwrap();
            assert!(
                !text.lines().any(|l| l.trim_start().starts_with('#')),
                "{f} has a comment line"
            );
            let n = text.lines().next().unwrap().split(',').count();
            for (k, l) in text.lines().enumerate().skip(1) {
                let cells: Vec<&str> = l.split(',').collect();
                assert_eq!(cells.len(), n, "{f} line {}", k + 1);
                assert!(
                    cells.iter().all(|c| c.parse::<f64>().is_ok()),
                    "{f} line {}: {l}",
                    k + 1
                );
            }
        }
        assert!(std::fs::metadata(dir.join("i/psd.png")).unwrap().len() > 1000);
        for sub in ["c", "t", "i"] {
            for e in std::fs::read_dir(dir.join(sub)).unwrap() {
                let name = e.unwrap().file_name().to_string_lossy().into_owned();
                assert!(!name.contains(".partial"), "{sub}/{name} left behind");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
