//! The `plan` and `structures` commands, run as the real binary in a temporary folder: exit
//! codes, the JSON contract, one-line errors naming brick and field, folder summaries.

mod common;
use common::{run, stderr, stdout, write_file as write};

#[test]
fn default_plan_is_the_reference_structure_with_one_unit() {
    let out = run(&["plan"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.starts_with("feasible: 7 bricks in 6 steps (1 with a subassembly)"),
        "{text}"
    );
    assert!(text.contains("(unit 2x2_brick_1 + 2x2_brick_9)"), "{text}");
    assert!(text.contains("rejected on the way:"), "{text}");
}

#[test]
fn json_contract() {
    let out = run(&[
        "plan",
        "datasets/structures/reference-7.yaml",
        "--format",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "feasible");
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 6);
    let mut placed = Vec::new();
    for s in steps {
        assert!(s["brick"].is_string() && s["layer"].is_u64());
        assert_eq!(s["press_point"].as_array().unwrap().len(), 3);
        assert!(s["grasp"]["point"].is_array() && s["grasp"]["side"] == "long");
        match s.get("subassembly") {
            Some(unit) => {
                let names: Vec<&str> = unit
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|n| n.as_str().unwrap())
                    .collect();
                assert_eq!(names, ["2x2_brick_1", "2x2_brick_9"]);
                assert_eq!(s["brick"], "2x2_brick_9");
                placed.extend(names.iter().map(|n| n.to_string()));
            }
            None => placed.push(s["brick"].as_str().unwrap().to_string()),
        }
    }
    placed.sort();
    let mut all: Vec<String> = (1..=9)
        .filter(|i| ![6, 8].contains(i))
        .map(|i| {
            let kind = if i == 3 { "4x2" } else { "2x2" };
            format!("{kind}_brick_{i}")
        })
        .collect();
    all.sort();
    assert_eq!(placed, all);
}

#[test]
fn infeasible_plan_exits_3_with_reasons() {
    let out = run(&[
        "plan",
        "datasets/structures/reference-7.yaml",
        "--max-unit",
        "1",
        "--format",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(3));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "infeasible");
    assert_eq!(v["steps"].as_array().unwrap().len(), 0);
    let reasons = v["reasons"].as_array().unwrap();
    let by_brick = |name: &str| {
        reasons
            .iter()
            .find(|r| r["brick"] == name)
            .unwrap_or_else(|| panic!("{name}"))
    };
    for (brick, blockers) in [
        ("2x2_brick_1", vec!["2x2_brick_2", "4x2_brick_3"]),
        ("2x2_brick_2", vec!["2x2_brick_1", "4x2_brick_3"]),
        ("4x2_brick_3", vec!["2x2_brick_1", "2x2_brick_2"]),
    ] {
        let r = by_brick(brick);
        assert_eq!(r["rule"], 2, "{r}");
        let got: Vec<&str> = r["blocked_by"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b.as_str().unwrap())
            .collect();
        assert_eq!(got, blockers, "{brick}");
    }
    let text = stdout(&run(&[
        "plan",
        "datasets/structures/reference-7.yaml",
        "--max-unit",
        "1",
    ]));
    assert!(text.contains("no brick can be taken out of {"), "{text}");
}

#[test]
fn bad_input_is_one_line_naming_brick_and_field_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "type.yaml",
            "blocks:\n- {name: a, type: brick_9x9, color: red, pos: [0, 0, 0]}\n",
            "brick \"a\": field type: unknown brick type \"brick_9x9\"",
        ),
        (
            "colour.yaml",
            "blocks:\n- {name: a, type: brick_2x2, color: mauve, pos: [0, 0, 0]}\n",
            "brick \"a\": field color: unknown colour \"mauve\"",
        ),
        (
            "yaw.yaml",
            "blocks:\n- {name: a, type: brick_2x2, color: red, pos: [0, 0, 0], rotation: [0, 0, 30]}\n",
            "brick \"a\": field rotation: yaw 30° is not a multiple of 90°",
        ),
        (
            "overlap.yaml",
            "blocks:\n- {name: a, type: brick_4x2, color: red, pos: [0, 0, 0]}\n- {name: b, type: brick_2x2, color: red, pos: [0.032, 0, 0]}\n",
            "bricks \"a\" and \"b\" overlap",
        ),
        (
            "floating.yaml",
            "blocks:\n- {name: a, type: brick_2x2, color: red, pos: [0, 0, 0]}\n- {name: b, type: brick_2x2, color: red, pos: [0.096, 0.096, 0.0384]}\n",
            "brick \"b\": field pos: not connected to the plate",
        ),
        (
            "yaml.yaml",
            "blocks: [\n  {name: a,\n",
            "malformed YAML: line ",
        ),
        ("empty.yaml", "", "field blocks: the spec lists no bricks"),
        ("binary.yaml", "\u{0}\u{1}\u{2}\u{ff}", "malformed YAML"),
    ];
    for (name, text, want) in cases {
        let path = write(dir.path(), name, text);
        let out = run(&["plan", &path]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(
            err.starts_with(&format!("error: {path}: ")),
            "{name}: {err}"
        );
        assert!(err.contains(want), "{name}: {err:?} lacks {want:?}");
    }
    let out = run(&["plan", "no/such/spec.yaml"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        "error: no/such/spec.yaml: cannot read: No such file or directory (os error 2)\n"
    );
}

#[test]
fn folder_gives_a_verdict_per_spec_and_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        "datasets/structures/reference-7.yaml",
        dir.path().join("a.yaml"),
    )
    .unwrap();
    write(
        dir.path(),
        "b.yaml",
        "blocks:\n- {name: a, type: brick_2x2, color: red, pos: [0, 0, 0.005]}\n",
    );
    let out = run(&["plan", &dir.path().display().to_string(), "--max-unit", "2"]);
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert!(
        lines[0].ends_with("a.yaml: feasible, 6 steps, 1 with a subassembly"),
        "{text}"
    );
    assert!(lines[1].contains("b.yaml: bad input: "), "{text}");
    assert_eq!(
        lines[2],
        "total: 2 specs: 1 feasible (1 with a subassembly), 0 infeasible, 0 without verdict, 1 bad input"
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn structures_writes_feasible_specs_that_parse_back() {
    let dir = tempfile::tempdir().unwrap();
    let tier = dir.path().join("tier3");
    let out = run(&[
        "structures",
        "--tier",
        "3",
        "--count",
        "5",
        "--seed",
        "9",
        "-o",
        &tier.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let plan = run(&["plan", &tier.display().to_string()]);
    assert_eq!(plan.status.code(), Some(0));
    assert!(
        stdout(&plan).contains("\ntotal: 5 specs: 5 feasible"),
        "{}",
        stdout(&plan)
    );
    let out = run(&[
        "structures",
        "--family",
        "wall",
        "--bricks",
        "33",
        "-o",
        &dir.path().display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let json = run(&[
        "plan",
        &dir.path().join("wall-33.yaml").display().to_string(),
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["bricks"], 33);
    assert_eq!(v["status"], "feasible");
    let bad = run(&[
        "structures",
        "--tier",
        "7",
        "-o",
        &dir.path().display().to_string(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("7 is not in 1..=4"),
        "{}",
        stderr(&bad)
    );
}

#[test]
fn yaml_format_round_trips_the_status() {
    let out = run(&["plan", "--format", "yaml"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        stdout(&out).starts_with("status: feasible\n"),
        "{}",
        stdout(&out)
    );
}
