//! The lints and the interval analysis through the facade and the command
//! line: `compile` fills `Compiled::warnings`, `rewardc check` reports them
//! (JSON, `--deny-warnings`), `rewardc ranges` prints the intervals.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn rewardc(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rewardc"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

/// Writes `text` to a fresh file and returns its path.
fn temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rewardc-analysis-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn compile_fills_warnings_and_honours_allow_comments() {
    let text = std::fs::read_to_string(root().join("rewards/paper/z_priority.reward")).unwrap();
    let c = rewardc::compile("z_priority.reward", &text).unwrap();
    let codes: Vec<&str> = c.warnings.iter().map(|d| d.code.as_str()).collect();
    assert_eq!(codes, ["W0001", "W0016"]);
    let allowed = text.replace(
        "term z_first",
        "# rewardc: allow(dominant-term, policy-invariance)\nterm z_first",
    );
    assert!(rewardc::compile("z_priority.reward", &allowed)
        .unwrap()
        .warnings
        .is_empty());
    let vanilla = std::fs::read_to_string(root().join("rewards/paper/vanilla.reward")).unwrap();
    assert!(rewardc::compile("vanilla.reward", &vanilla)
        .unwrap()
        .warnings
        .is_empty());
}

#[test]
fn check_reports_lints_as_json_and_denies_warnings_but_not_notes() {
    let (code, out) = rewardc(&[
        "check",
        "--format",
        "json",
        "rewards/paper/axes_priority.reward",
    ]);
    assert_eq!(code, 0);
    let json: serde_json::Value = serde_json::from_str(&out).unwrap();
    let first = &json[0];
    assert_eq!(first["code"], "W0001");
    assert_eq!(first["name"], "dominant-term");
    assert_eq!(first["severity"], "warning");
    assert_eq!(first["line"], 18);
    assert_eq!(json[1]["severity"], "note");
    assert_eq!(
        rewardc(&[
            "check",
            "--deny-warnings",
            "rewards/paper/axes_priority.reward"
        ])
        .0,
        1
    );
    assert_eq!(
        rewardc(&["check", "--deny-warnings", "rewards/paper/vanilla.reward"]).0,
        0
    );
    // Only a note (policy-invariance): `--deny-warnings` passes.
    let note_only = temp(
        "note_only.reward",
        "reward n\ninput grip: vec3 from observation[0:3]\ninput achieved: vec3 from achieved_goal\ninput goal: vec3 from desired_goal\n\
         success dist(achieved, goal) < 0.05\nterm sparse = if success then 0 else -1\nterm approach = -0.1 * dist(grip, goal)\n",
    );
    let (code, out) = rewardc(&["check", "--deny-warnings", note_only.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("note[W0016]"), "{out}");
}

#[test]
fn human_check_says_which_terms_dominate_and_by_how_much() {
    let (_, out) = rewardc(&[
        "check",
        "rewards/paper/vanilla.reward",
        "rewards/paper/z_priority.reward",
        "rewards/paper/axes_priority.reward",
        "rewards/paper/manhattan.reward",
    ]);
    for want in [
        "term `z_first` (range [-7, 0]) outweighs the success signal `sparse` (range [-1, 0]) by 7x per step",
        "term `axes` (range [-11.05, 0]) outweighs the success signal `sparse` (range [-1, 0]) by 11x per step",
        "term `manhattan` (range [-8.5, 0]) outweighs the success signal `sparse` (range [-1, 0]) by 8.5x per step",
        "the z axis alone is 5.5x the success signal",
        "the robot preferred to not move in the z-direction",
    ] {
        assert!(out.contains(want), "missing {want:?} in:\n{out}");
    }
}

#[test]
fn ranges_prints_terms_and_total_as_json() {
    let (code, out) = rewardc(&[
        "ranges",
        "--format",
        "json",
        "rewards/paper/axes_priority.reward",
    ]);
    assert_eq!(code, 0);
    let json: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(json["terms"]["sparse"], serde_json::json!([-1.0, 0.0]));
    assert_eq!(json["terms"]["axes"], serde_json::json!([-11.05, 0.0]));
    assert_eq!(json["total"], serde_json::json!([-12.05, 0.0]));
    assert_eq!(
        json["success"],
        serde_json::json!({"possible": true, "certain": false})
    );
    // Unbounded ends are strings; a param override changes the ranges.
    let open = temp("open.reward", "reward o\ninput x: scalar\ninput y: scalar in 0 .. 2\nparam w = 1\nterm a = x\nterm b = w * y\n");
    let (code, out) = rewardc(&[
        "ranges",
        "--format",
        "json",
        open.to_str().unwrap(),
        "--param",
        "w=3",
    ]);
    assert_eq!(code, 0);
    let json: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(json["terms"]["a"], serde_json::json!(["-inf", "inf"]));
    assert_eq!(json["terms"]["b"], serde_json::json!([0.0, 6.0]));
    assert_eq!(json["total"], serde_json::json!(["-inf", "inf"]));
    assert_eq!(json["success"], serde_json::Value::Null);
}

#[test]
fn ranges_prints_a_table() {
    let (code, out) = rewardc(&["ranges", "rewards/paper/axes_priority.reward"]);
    assert_eq!(code, 0);
    for want in [
        "let   d ",
        "term  axes ",
        "[-11.05, 0]",
        "total",
        "possible, not certain",
    ] {
        assert!(out.contains(want), "missing {want:?} in:\n{out}");
    }
    assert_eq!(rewardc(&["ranges", "no/such/file.reward"]).0, 2);
}

#[test]
fn explain_prints_lint_pages() {
    let (code, out) = rewardc(&["explain", "W0001"]);
    assert_eq!(code, 0);
    assert!(out.starts_with("# W0001: dominant-term"));
    assert!(
        out.contains("warning[W0001]"),
        "the page shows the rendered diagnostic"
    );
    assert_eq!(rewardc(&["explain", "policy-invariance"]).0, 0);
}
