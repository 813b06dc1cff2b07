//! The committed JSON Schemas in schemas/ are generated from the Rust types; this test fails
//! when they drift. Regenerate with `SOILBIN_BLESS=1 cargo test --test cli schemas`.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] fns

use std::path::Path;

/// The one list, as `soilbin schema` prints it.
fn all() -> Vec<(&'static str, schemars::Schema)> {
    soilbin_workflow::json_schemas()
}

#[test]
fn committed_schemas_match_the_types() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../schemas");
    let bless = std::env::var_os("SOILBIN_BLESS").is_some();
    let mut drifted = Vec::new();
    for (name, schema) in all() {
        let text = serde_json::to_string_pretty(&schema).unwrap() + "\n";
        let path = dir.join(name);
        if bless {
            std::fs::write(&path, &text).unwrap();
            continue;
        }
        match std::fs::read_to_string(&path) {
            Ok(committed) if committed == text => {}
            Ok(_) => drifted.push(format!("{name} differs from the types")),
            Err(e) => drifted.push(format!("{name}: {e}")),
        }
    }
    assert!(
        drifted.is_empty(),
        "schemas drifted (run SOILBIN_BLESS=1 cargo test --test cli schemas): {drifted:?}"
    );
    // Every committed schema has a type behind it.
    let known: Vec<&str> = all().iter().map(|(n, _)| *n).collect();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(
            known.contains(&name.as_str()),
            "schemas/{name} has no type behind it"
        );
    }
}

#[test]
fn model_schema_and_reader_agree_on_the_example_and_on_unknown_keys() {
    // No JSON Schema validator is a dependency; this checks the schema's own statements that make
    // a typo invalid (no additional properties at the top and among the effects) and that the
    // reader refuses the same typo.
    let example: soilbin_model::ModelFile = serde_json::from_str(
        r#"{"soils": {"natural": {"kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}},
            "stress": {"a0": 0.4, "a1": 0.3}, "effects": {"slip_sinkage": {"n1": 0.4}}}"#,
    )
    .unwrap();
    assert!(example.build().is_ok());
    let schema = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../schemas/model.schema.json"),
    )
    .unwrap();
    let schema: serde_json::Value = serde_json::from_str(&schema).unwrap();
    assert_eq!(schema["required"], serde_json::json!(["soils", "stress"]));
    assert_eq!(schema["additionalProperties"], serde_json::json!(false));
    let effects = &schema["$defs"]["EffectsSpec"];
    assert_eq!(effects["additionalProperties"], serde_json::json!(false));
    let ids: Vec<&str> = effects["properties"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    // Every id of the model's registry, in the file's (alphabetical) order.
    let mut registry = soilbin_model::EffectId::ALL.map(soilbin_model::EffectId::as_str);
    registry.sort_unstable();
    assert_eq!(ids, registry);
    let typo = r#"{"soils": {}, "stress": {"a0": 0.4, "a1": 0.3}, "effects": {"slip_sinkge": {"n1": 0.4}}}"#;
    let err = serde_json::from_str::<soilbin_model::ModelFile>(typo).unwrap_err();
    assert!(
        err.to_string().contains("unknown field `slip_sinkge`"),
        "{err}"
    );
}

#[test]
fn soilbin_schema_prints_the_committed_schemas_and_refuses_an_unknown_name() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../schemas");
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_soilbin"))
            .arg("schema")
            .args(args)
            .output()
            .unwrap()
    };
    // The list is the committed folder's, by short name.
    let listed = String::from_utf8(run(&[]).stdout).unwrap();
    let mut committed: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.trim_end_matches(".schema.json").to_string()
        })
        .collect();
    committed.sort();
    assert_eq!(listed.lines().collect::<Vec<_>>(), committed);
    // Each prints byte for byte what schemas/ holds, by short or file name.
    for name in ["model", "discovery.schema.json", "campaign"] {
        let o = run(&[name]);
        assert!(o.status.success());
        let file = format!("{}.schema.json", name.trim_end_matches(".schema.json"));
        assert_eq!(
            String::from_utf8(o.stdout).unwrap(),
            std::fs::read_to_string(dir.join(file)).unwrap()
        );
    }
    let o = run(&["modle"]);
    assert!(!o.status.success());
    let stderr = String::from_utf8(o.stderr).unwrap();
    assert!(
        stderr.contains("no schema named \"modle\"; the schemas are: campaign, ")
            && stderr.contains(", model, "),
        "{stderr}"
    );
}

#[test]
fn no_help_text_points_at_the_repository_schemas_folder() {
    // An installed binary has no schemas/: help texts name `soilbin schema NAME` instead.
    let help = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_soilbin"))
            .args(args)
            .arg("--help")
            .output()
            .unwrap();
        String::from_utf8(o.stdout).unwrap()
    };
    let top = help(&[]);
    let commands: Vec<&str> = top
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert!(commands.len() >= 12, "{commands:?}");
    for c in commands {
        let text = help(&[c]);
        assert!(!text.contains("schemas/"), "soilbin {c} --help: {text}");
    }
}

#[test]
fn a_soil_is_one_of_the_two_forms_in_the_schema_as_in_the_reader() {
    let schema: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../schemas/model.schema.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let defs = &schema["$defs"];
    let one_of: Vec<&str> = defs["SoilSpec"]["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["$ref"].as_str().unwrap().trim_start_matches("#/$defs/"))
        .collect();
    assert_eq!(one_of.len(), 2);
    let required = |def: &str| -> Vec<String> {
        defs[def]["required"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    };
    let (bekker, reece) = (required(one_of[0]), required(one_of[1]));
    assert!(bekker.contains(&"kc".to_string()) && !bekker.contains(&"form".to_string()));
    assert!(reece.contains(&"form".to_string()) && reece.contains(&"density_kg_m3".to_string()));
    for def in one_of {
        assert_eq!(defs[def]["additionalProperties"], serde_json::json!(false));
    }
    // The reader refuses the mix the schema refuses.
    let mixed = r#"{"soils": {"natural": {"kc": 1400, "kphi_prime": 52, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}}"#;
    assert!(serde_json::from_str::<soilbin_model::ModelFile>(mixed).is_err());
}
