//! `orchestrator scenario-schema`: the JSON Schema of scenario files, checked by an independent
//! validator (Python's `jsonschema`, draft 7) against what the parser accepts and refuses: every
//! shipped scenario validates, and each of a set of edits the parser refuses (an unknown key, a
//! misspelled model, a string for a number) is refused by the schema too. Uses the venv's Python
//! (`tests::python`); without one it prints SKIP and passes.

use std::time::Duration;
use tests::{TestRun, output_within, python, repo};

/// Reads the schema (argv 1) and the scenario files (argv 2…, TOML) and prints, per file, `ok` or
/// `refused: <the validator's first error>`.
const CHECK_PY: &str = r#"
import json, sys, tomllib
import jsonschema
schema = json.load(open(sys.argv[1]))
jsonschema.Draft7Validator.check_schema(schema)
v = jsonschema.Draft7Validator(schema)
for path in sys.argv[2:]:
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    err = next(iter(sorted(v.iter_errors(doc), key=lambda e: e.path)), None)
    print(f"{path}: ok" if err is None else f"{path}: refused: {err.message}")
"#;

#[test]
fn the_schema_accepts_the_shipped_scenarios_and_refuses_what_the_parser_refuses() {
    let Some(py) = python() else { return };
    let t = TestRun::new("scenario-schema");
    let o = output_within(t.tool(&["scenario-schema"]), Duration::from_secs(30));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let schema = t.path("scenario.schema.json");
    std::fs::write(&schema, &o.stdout).unwrap();

    let mut shipped: Vec<_> = std::fs::read_dir(repo().join("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    shipped.sort();
    assert!(shipped.len() >= 5, "{shipped:?}");
    let base =
        std::fs::read_to_string(repo().join("scenarios/straight_low_conicity.toml")).unwrap();
    // Edits of the default scenario, each refused by the parser too (checked below: `run` exits
    // 2 on them before it starts anything).
    let bad = [
        (
            "unknown_key",
            base.replacen("[run]", "[run]\nstep_size = 0.001", 1),
        ),
        (
            "misspelled_model",
            base.replacen("model = \"fsd\"", "model = \"fds\"", 1),
        ),
        (
            "string_for_number",
            base.replacen("speed_km_per_h = 200.0", "speed_km_per_h = \"200\"", 1),
        ),
        (
            "unknown_vehicle_key",
            base.replacen(
                "[vehicle.params]",
                "[vehicle.params]\nwheel_mass_kg = 1.0",
                1,
            ),
        ),
    ];
    let mut args = vec![schema.clone()];
    args.extend(shipped.iter().cloned());
    for (name, text) in &bad {
        assert_ne!(text, &base, "{name}: the edit did not apply");
        args.push(t.scenario(&format!("{name}.toml"), text));
    }
    let mut c = std::process::Command::new(py);
    c.arg("-c").arg(CHECK_PY).args(&args);
    let o = output_within(c, Duration::from_secs(60));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for p in &shipped {
        assert!(out.contains(&format!("{}: ok", p.display())), "{out}");
    }
    for (name, _) in &bad {
        let line = out
            .lines()
            .find(|l| l.contains(&format!("{name}.toml")))
            .unwrap_or_else(|| panic!("{name}: no line in {out}"));
        assert!(
            line.contains("refused"),
            "the schema accepts {name}: {line}"
        );
        // …and the parser refuses it: exit 2, nothing started.
        let r = output_within(
            t.orchestrator(&["run", t.path(&format!("{name}.toml")).to_str().unwrap()]),
            Duration::from_secs(30),
        );
        assert_eq!(
            r.status.code(),
            Some(2),
            "{name}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
    }
}
