//! Writes example wheel–rail reports into a directory (default `target/wheelrail-reports`):
//! conicity of plain S1002/UIC60 1:40 (flange back 1353 and 1360 mm), of the three shipped
//! states, and TB/T 3352 / German irregularities with their PSDs.
//! Run: `cargo run --release -p orchestrator --example wheelrail_reports [DIR]`.
use orchestrator::reports::wheelrail::*;
use vehicle_proc::wheelrail::{
    conicity::standard_amplitudes_m, contact::*, irregularity::Spectrum, states,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "target/wheelrail-reports".into()),
    );
    for (name, fb) in [("s1002_fb1353", 1.353), ("s1002_fb1360", 1.360)] {
        let p = WheelsetParams {
            flange_back_m: fb,
            ..WheelsetParams::default()
        };
        let t = ContactTable::build(&states::s1002(), &states::uic60(), &p)?;
        let c = write_conicity(
            &out.join(name),
            ConicitySource::Table(&t),
            &standard_amplitudes_m(),
        )?;
        println!("{name}: conicity(3 mm) = {:?}", c[20].1);
    }
    for s in states::WheelRailState::ALL {
        let t = states::contact_table(s);
        let c = write_conicity(
            &out.join(format!("state_{s:?}").to_lowercase()),
            ConicitySource::Table(&t),
            &standard_amplitudes_m(),
        )?;
        println!("{s:?}: conicity(3 mm) = {:?}", c[20].1);
    }
    for sp in [Spectrum::Tbt3352, Spectrum::GermanLow, Spectrum::GermanHigh] {
        let irr = write_irregularity(
            &out.join(format!("irregularity_{sp:?}").to_lowercase()),
            sp,
            800.0,
            1,
            (2.0, 200.0),
        )?;
        println!(
            "{sp:?}: rms (mm) {:?}",
            irr.rms_m().map(|v| (v * 1e4).round() / 10.0)
        );
    }
    println!("written to {}", out.display());
    Ok(())
}
