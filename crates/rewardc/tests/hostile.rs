//! `rewardc check` on the hostile corpus (`tests/hostile/`, see
//! `docs/reliability.md`): every file gets its exit code (0 or 1) with a
//! diagnostic for 1, within a bounded time and address space, and never a
//! panic, a stack overflow or a kill. The big files are generated here from
//! `tests/hostile/cases.json` rather than committed.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A kill guard, not a timing: a case that needs this long is stuck.
const GUARD: Duration = Duration::from_secs(120);
/// The address space the CLI may map, in KiB (`ulimit -v`).
const MEMORY_KIB: u64 = 4 << 20;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/hostile")
}

/// One file of the corpus: its name, its bytes and the exit code it must
/// give (`None`: 0 or 1).
struct Case {
    name: String,
    bytes: Vec<u8>,
    exit: Option<i32>,
}

/// `parts` concatenated: each `[text, count]` repeated `count` times, with
/// `{i}` in `text` replaced by the repetition's index.
fn expand(parts: &[serde_json::Value]) -> Vec<u8> {
    let mut out = String::new();
    for part in parts {
        let text = part[0].as_str().expect("a part's text");
        let count = part[1].as_u64().expect("a part's count");
        if text.contains("{i}") {
            for i in 0..count {
                out.push_str(&text.replace("{i}", &i.to_string()));
            }
        } else {
            out.push_str(&text.repeat(count as usize));
        }
    }
    out.into_bytes()
}

/// The template with each keyword put in place of, and inserted before,
/// each of its tokens.
fn keyword_positions(template: &str, keywords: &[serde_json::Value]) -> Vec<Case> {
    let tokens: Vec<&str> = template.split(' ').collect();
    let mut out = Vec::new();
    for k in keywords {
        let k = k.as_str().expect("a keyword");
        for i in 0..=tokens.len() {
            for replace in [true, false] {
                if replace && i == tokens.len() {
                    continue;
                }
                let mut t = tokens.clone();
                if replace {
                    t[i] = k;
                } else {
                    t.insert(i, k);
                }
                let how = if replace { "at" } else { "before" };
                out.push(Case {
                    name: format!("keyword_{k}_{how}_{i}"),
                    bytes: t.join(" ").into_bytes(),
                    exit: None,
                });
            }
        }
    }
    out
}

fn corpus() -> Vec<Case> {
    let manifest = std::fs::read_to_string(root().join("cases.json")).expect("cases.json");
    let manifest: serde_json::Value = serde_json::from_str(&manifest).expect("cases.json parses");
    let mut out = Vec::new();
    for case in manifest.as_array().expect("a list of cases") {
        if let Some(template) = case.get("template") {
            let keywords = case["keywords"].as_array().expect("keywords");
            out.extend(keyword_positions(
                template.as_str().expect("text"),
                keywords,
            ));
            continue;
        }
        let name = case["name"].as_str().expect("a name").to_string();
        let bytes = match case.get("file") {
            Some(file) => std::fs::read(root().join(file.as_str().expect("a file name")))
                .expect("a corpus file"),
            None => expand(case["parts"].as_array().expect("parts")),
        };
        let exit = Some(case["exit"].as_i64().expect("an exit code") as i32);
        out.push(Case { name, bytes, exit });
    }
    out
}

/// Runs `rewardc check FILES...` under the memory limit and the kill
/// guard; returns the exit code and the output, or why there is none.
fn check(files: &[PathBuf]) -> Result<(i32, String), String> {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {MEMORY_KIB} && exec \"$0\" check \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_rewardc"))
        .args(files)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run rewardc");
    // Drain the pipes on threads so a large output cannot block the child.
    let mut stdout = child.stdout.take().expect("stdout");
    let mut stderr = child.stderr.take().expect("stderr");
    let out = std::thread::spawn(move || {
        let mut s = Vec::new();
        stdout.read_to_end(&mut s).map(|_| s)
    });
    let err = std::thread::spawn(move || {
        let mut s = Vec::new();
        stderr.read_to_end(&mut s).map(|_| s)
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for rewardc") {
            break status;
        }
        if start.elapsed() > GUARD {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("did not finish within {GUARD:?}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut text = String::from_utf8_lossy(&out.join().unwrap().unwrap()).into_owned();
    text.push_str(&String::from_utf8_lossy(&err.join().unwrap().unwrap()));
    match status.code() {
        Some(code) => Ok((code, text)),
        None => Err(format!("killed by a signal ({status:?})\n{}", head(&text))),
    }
}

fn write_all(dir: &Path, cases: &[Case]) -> Vec<PathBuf> {
    cases
        .iter()
        .map(|c| {
            let path = dir.join(format!("{}.reward", c.name));
            std::fs::write(&path, &c.bytes).expect("write a corpus file");
            path
        })
        .collect()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rewardc-hostile-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    dir
}

#[test]
fn every_hostile_file_gets_its_exit_code_and_a_diagnostic() {
    let cases: Vec<Case> = corpus().into_iter().filter(|c| c.exit.is_some()).collect();
    assert!(cases.len() >= 60, "the corpus lost cases: {}", cases.len());
    let dir = scratch("files");
    let paths = write_all(&dir, &cases);
    let mut failures = Vec::new();
    for (case, path) in cases.iter().zip(&paths) {
        let want = case.exit.expect("filtered");
        let (code, out) = match check(std::slice::from_ref(path)) {
            Ok(answer) => answer,
            Err(why) => {
                failures.push(format!("{}: {why}", case.name));
                continue;
            }
        };
        if code != want {
            failures.push(format!(
                "{}: exit {code}, expected {want}\n{}",
                case.name,
                head(&out)
            ));
        } else if code == 1 && !out.contains("error[E") {
            failures.push(format!(
                "{}: exit 1 without a diagnostic\n{}",
                case.name,
                head(&out)
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn every_keyword_in_every_position_is_answered() {
    let cases: Vec<Case> = corpus().into_iter().filter(|c| c.exit.is_none()).collect();
    assert!(cases.len() > 1000, "{}", cases.len());
    let dir = scratch("keywords");
    let paths = write_all(&dir, &cases);
    // Many files per run; a crash on any one fails the run.
    let mut failed = 0;
    for chunk in paths.chunks(200) {
        let (code, out) = check(chunk).unwrap_or_else(|why| panic!("{why}"));
        assert!(code == 0 || code == 1, "exit {code}\n{}", head(&out));
        failed += out.matches("error[E").count();
    }
    let _ = std::fs::remove_dir_all(&dir);
    // Most mutations are errors; a keyword where a name or operator stands is never valid.
    assert!(
        failed > cases.len() / 2,
        "{failed} errors for {} files",
        cases.len()
    );
}

#[test]
fn a_directory_or_a_missing_file_is_a_usage_error() {
    let dir = scratch("usage");
    let (code, out) = check(std::slice::from_ref(&dir)).unwrap();
    assert_eq!(code, 2, "{out}");
    let (code, out) = check(&[dir.join("missing.reward")]).unwrap();
    assert_eq!(code, 2, "{out}");
    assert!(!out.is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

fn head(text: &str) -> String {
    text.chars().take(600).collect()
}
