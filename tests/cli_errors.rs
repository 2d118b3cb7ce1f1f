//! Exit codes, messages and help of every command, run as the real binary: bad input is exit 2
//! everywhere with one line that says each thing once; unknown keys are named with the closest
//! known one; `plan DIR` lists bad specs in every format; every option is described with its
//! range and offered only where it is used.

mod common;

use clap::CommandFactory;
use common::{run, stderr, stdout, write_file as write};
use duplo_batch::cli::Cli;

/// No `: `-separated part of a message is said twice.
fn assert_said_once(message: &str) {
    let parts: Vec<&str> = message.trim_end().split(": ").collect();
    for (i, p) in parts.iter().enumerate() {
        assert!(
            p.len() < 8 || !parts[i + 1..].contains(p),
            "{p:?} is said twice in {message:?}"
        );
    }
}

fn assert_bad_input(args: &[&str], want: &str) {
    let out = run(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert_eq!(err.trim_end(), want, "{args:?}");
    assert_said_once(&err);
}

#[test]
fn every_bad_input_is_exit_2_with_one_line_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let random: Vec<u8> = (0u32..400)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    let noise = write(dir.path(), "noise.yaml", &random);
    let missing = dir.path().join("missing.yaml").display().to_string();
    let enoent = "No such file or directory (os error 2)";
    assert_bad_input(
        &["plan", &noise],
        &format!("error: {noise}: cannot read: stream did not contain valid UTF-8"),
    );
    assert_bad_input(
        &["plan", &missing],
        &format!("error: {missing}: cannot read: {enoent}"),
    );
    assert_bad_input(
        &["synth", "--spec", &missing, "-o", "/dev/null"],
        &format!("error: {missing}: cannot read: {enoent}"),
    );
    assert_bad_input(
        &["plan", "--catalog", &missing],
        &format!("error: {missing}: cannot read: {enoent}"),
    );
    assert_bad_input(
        &["catalog", "--catalog", &missing],
        &format!("error: {missing}: cannot read: {enoent}"),
    );
    let bad_catalog = write(dir.path(), "catalog.yaml", b"stud_pitch_m: [1\n");
    let out = run(&["plan", "--catalog", &bad_catalog]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_said_once(&stderr(&out));
    let malformed = write(dir.path(), "m.yaml", b"blocks:\n- {name: a, pos: [0, 0\n");
    let out = run(&["plan", &malformed]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.starts_with(&format!(
            "error: {malformed}: malformed YAML: line 2 column "
        )),
        "{err}"
    );
    assert_eq!(err.matches("line 2").count(), 1, "{err}");
    assert_eq!(err.matches("error").count(), 1, "{err}");
}

#[test]
fn an_unknown_key_is_named_with_the_closest_known_one_and_a_wrong_type_names_its_field() {
    let dir = tempfile::tempdir().unwrap();
    let colour = write(
        dir.path(),
        "colour.yaml",
        b"blocks:\n- name: a\n  type: brick_2x2\n  colour: red\n  pos: [0, 0, 0]\n",
    );
    assert_bad_input(
        &["plan", &colour],
        &format!(
            "error: {colour}: line 4 column 3: unknown field \"colour\" (did you mean \"color\"?)"
        ),
    );
    let wrong = write(
        dir.path(),
        "wrong.yaml",
        b"blocks:\n- name: a\n  type: brick_2x2\n  color: red\n  pos: abc\n",
    );
    assert_bad_input(
        &["plan", &wrong],
        &format!(
            "error: {wrong}: malformed YAML: line 5 column 8: field pos: expected sequence start"
        ),
    );
    // A WorkBenchMark ground-truth file (target and initial bricks) is still a valid spec.
    let truth = common::external("workbenchmark/ground_truth/tier1/task_001.yaml");
    let out = run(&["plan", &truth.display().to_string()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

#[test]
fn plan_folder_lists_bad_specs_in_every_format_and_an_empty_folder_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        "datasets/structures/reference-7.yaml",
        dir.path().join("a.yaml"),
    )
    .unwrap();
    write(
        dir.path(),
        "b.yaml",
        b"blocks:\n- {name: x, typ: brick_2x2}\n",
    );
    let folder = dir.path().display().to_string();
    let out = run(&["plan", &folder, "--format", "json"]);
    assert_eq!(out.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let entries = v.as_array().unwrap();
    assert_eq!(entries.len(), 2);
    assert_eq!(entries[0]["plan"]["status"], "feasible");
    assert_eq!(entries[1]["spec"], format!("{folder}/b.yaml"));
    assert_eq!(
        entries[1]["error"],
        format!(
            "{folder}/b.yaml: line 2 column 13: unknown field \"typ\" (did you mean \"type\"?)"
        )
    );
    assert!(entries[1].get("plan").is_none());

    let out = run(&["plan", &folder, "--format", "yaml"]);
    assert_eq!(out.status.code(), Some(2));
    let text = stdout(&out);
    assert!(text.starts_with("- spec: "), "{text}");
    assert!(text.contains("status: feasible"), "{text}");
    assert!(text.contains("  error: "), "{text}");

    let out = run(&["plan", &folder]);
    let text = stdout(&out);
    assert!(
        text.contains(&format!(
            "{folder}/b.yaml: bad input: line 2 column 13: unknown field \"typ\""
        )),
        "{text}"
    );
    assert_said_once(text.lines().nth(1).unwrap());

    let empty = tempfile::tempdir().unwrap();
    let out = run(&["plan", &empty.path().display().to_string()]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "warning: {}: no .yaml specs in this folder\n",
            empty.path().display()
        )
    );
    assert_eq!(stdout(&out), "");
}

/// Options whose value is a number state their valid range in their help.
fn states_a_range(help: &str) -> bool {
    [" to ", "at most", "any 64-bit", "above 0", "nanoseconds"]
        .iter()
        .any(|p| help.contains(p))
}

#[test]
fn every_option_is_described_with_its_range_and_offered_only_where_used() {
    let cli = Cli::command();
    let mut checked = 0;
    for sub in cli.get_subcommands() {
        assert!(
            sub.get_about().is_some(),
            "{} has no description",
            sub.get_name()
        );
        for arg in sub.get_arguments() {
            let id = arg.get_id().as_str();
            if id == "help" || id == "version" {
                continue;
            }
            let help = arg.get_help().map(|h| h.to_string()).unwrap_or_default();
            assert!(!help.is_empty(), "{} {id}: no description", sub.get_name());
            let numeric = arg
                .get_default_values()
                .first()
                .and_then(|v| v.to_str())
                .is_some_and(|v| v.parse::<f64>().is_ok());
            if numeric {
                assert!(
                    states_a_range(&help),
                    "{} --{id}: {help:?} gives no range",
                    sub.get_name()
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 50, "only {checked} options walked");

    let offers = |sub: &str, long: &str| {
        cli.find_subcommand(sub)
            .unwrap()
            .get_arguments()
            .any(|a| a.get_long() == Some(long))
    };
    for sub in ["inspect", "export"] {
        assert!(!offers(sub, "catalog"), "{sub} offers --catalog");
    }
    for sub in ["inspect", "plan", "structures", "catalog"] {
        assert!(!offers(sub, "quiet"), "{sub} offers --quiet");
    }
    for sub in [
        "plan",
        "structures",
        "synth",
        "synth-campaign",
        "catalog",
        "perceive",
    ] {
        assert!(offers(sub, "catalog"), "{sub} lacks --catalog");
    }
    let out = run(&["inspect", "--catalog", "/nope", "x.mcap"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("unexpected argument '--catalog'"));
}

#[test]
fn catalog_prints_the_mesh_column() {
    let out = run(&["catalog"]);
    assert_eq!(out.status.code(), Some(0));
    let text = stdout(&out);
    let header = text.lines().next().unwrap();
    assert!(header.contains("mesh"), "{header}");
    let line = text.lines().find(|l| l.starts_with("brick_2x4 ")).unwrap();
    assert!(line.contains("3011.dat (yaw 90)"), "{line}");
    let line = text.lines().find(|l| l.starts_with("brick_1x2 ")).unwrap();
    assert!(line.contains(" - "), "{line}");
}
