//! `orchestrator conicity` and `orchestrator irregularity`: the wheel–rail tools (EN 15302
//! equivalent conicity, track irregularity spectra).

use crate::cli::{ConicityArgs, IrregularityArgs};
use crate::commands::bad_input;
use orchestrator::reports::wheelrail::{
    ConicitySource, ReportError, write_conicity, write_irregularity,
};
use schemas::validate::Validate;
use std::process::ExitCode;
use vehicle_proc::wheelrail::conicity::{DeltaR, standard_amplitudes_m};
use vehicle_proc::wheelrail::contact::{ContactTable, WheelsetParams};
use vehicle_proc::wheelrail::profile::{Profile, ProfileKind};

pub(crate) fn conicity(a: ConicityArgs) -> anyhow::Result<ExitCode> {
    let amps = standard_amplitudes_m();
    let curve = if let Some(dr) = &a.delta_r {
        let text = match std::fs::read_to_string(dr) {
            Ok(t) => t,
            Err(e) => return Ok(bad_input(format!("{}: cannot read: {e}", dr.display()))),
        };
        let d = match DeltaR::parse_csv(&dr.display().to_string(), &text) {
            Ok(d) => d,
            Err(e) => return Ok(bad_input(e)),
        };
        write_conicity(&a.out, ConicitySource::DeltaR(&d), &amps)?
    } else {
        let (Some(w), Some(r)) = (&a.wheel, &a.rail) else {
            return Ok(bad_input(
                "give --wheel FILE and --rail FILE, or --delta-r FILE",
            ));
        };
        let wheel = match Profile::read_any(w, ProfileKind::Wheel) {
            Ok(p) => p,
            Err(e) => return Ok(bad_input(format!("--wheel {}: {e}", w.display()))),
        };
        let rail = match Profile::read_any(r, ProfileKind::Rail) {
            Ok(p) => p,
            Err(e) => return Ok(bad_input(format!("--rail {}: {e}", r.display()))),
        };
        for w in wheel.warnings.iter().chain(&rail.warnings) {
            eprintln!("warning: {}", crate::output::clean(w));
        }
        let mut p = WheelsetParams::default();
        if let Some(g) = a.gauge_mm {
            p.track_gauge_m = g * 1e-3;
        }
        if let Some(f) = a.flange_back_mm {
            p.flange_back_m = f * 1e-3;
        }
        if let Some(r) = a.radius_mm {
            p.nominal_radius_m = r * 1e-3;
        }
        if let Some(i) = a.rail_inclination {
            p.rail_rotation_rad = (1.0 / i).atan();
        }
        if let Err(e) = p.validate("") {
            return Ok(bad_input(e));
        }
        let table = match ContactTable::build(&wheel, &rail, &p) {
            Ok(t) => t,
            Err(e) => return Ok(bad_input(e)),
        };
        write_conicity(&a.out, ConicitySource::Table(&table), &amps)?
    };
    out!("amplitude_mm  conicity");
    for (y, c) in &curve {
        match c {
            Some(c) => out!("{:>12.2}  {c:.4}", y * 1e3),
            None => out!("{:>12.2}  (orbit leaves the tabulated range)", y * 1e3),
        }
    }
    eprintln!(
        "wrote {}/contact.csv, conicity.csv and plots",
        a.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

pub(crate) fn irregularity(a: IrregularityArgs) -> anyhow::Result<ExitCode> {
    let spectrum = match a.spectrum.parse() {
        Ok(s) => s,
        Err(e) => return Ok(bad_input(format!("--spectrum {}: {e}", a.spectrum))),
    };
    if !(a.length_m.is_finite() && a.length_m > 0.0) {
        return Ok(bad_input(format!(
            "--length-m = {}: must be > 0",
            a.length_m
        )));
    }
    match write_irregularity(
        &a.out,
        spectrum,
        a.length_m,
        a.seed,
        (a.min_wavelength_m, a.max_wavelength_m),
    ) {
        Ok(irr) => {
            let r = irr.rms_m();
            out!(
                "rms (mm): alignment {:.3}, vertical {:.3}, cross level {:.3}, gauge {:.3}",
                r[0] * 1e3,
                r[1] * 1e3,
                r[2] * 1e3,
                r[3] * 1e3
            );
            eprintln!(
                "wrote {}/irregularity.csv, psd.csv, psd.png",
                a.out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        // The realisation asked for is not possible: bad input.
        Err(e @ ReportError::Irregularity(_)) => Ok(bad_input(e)),
        // A file or the directory could not be written (a full disk, …): exit 1 with the OS
        // error and the file, as every other output.
        Err(e) => Err(e.into()),
    }
}
