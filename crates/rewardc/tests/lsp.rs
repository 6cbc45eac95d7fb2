//! `rewardc lsp` end to end: the built binary, spoken to over pipes in
//! JSON-RPC as an editor would.

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::time::{Duration, Instant};

struct Client {
    child: Child,
    stdin: ChildStdin,
    incoming: Receiver<Value>,
    next_id: i64,
    /// Notifications read while waiting for something else.
    seen: Vec<Value>,
    /// The server's cache directory (`XDG_CACHE_HOME`), a fresh one: the
    /// server links its pages on the documentation site, writing nothing here.
    cache: PathBuf,
}

const TIMEOUT: Duration = Duration::from_secs(30);

impl Client {
    fn start() -> Client {
        static STARTED: AtomicUsize = AtomicUsize::new(0);
        // A space, to see the links percent-encoded.
        let cache = std::env::temp_dir().join(format!(
            "rewardc lsp-cache-{}-{}",
            std::process::id(),
            STARTED.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&cache);
        let mut child = Command::new(env!("CARGO_BIN_EXE_rewardc"))
            .arg("lsp")
            .env("XDG_CACHE_HOME", &cache)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start `rewardc lsp`");
        let stdin = child.stdin.take().expect("stdin");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            loop {
                let mut length = None;
                loop {
                    let mut line = String::new();
                    if r.read_line(&mut line).unwrap_or(0) == 0 {
                        return;
                    }
                    let line = line.trim_end();
                    if line.is_empty() {
                        break;
                    }
                    if let Some(n) = line.strip_prefix("Content-Length: ") {
                        length = n.parse::<usize>().ok();
                    }
                }
                let mut body = vec![0; length.expect("a Content-Length header")];
                r.read_exact(&mut body).expect("a message body");
                let v: Value = serde_json::from_slice(&body).expect("JSON");
                if tx.send(v).is_err() {
                    return;
                }
            }
        });
        let mut c = Client {
            child,
            stdin,
            incoming: rx,
            next_id: 1,
            seen: Vec::new(),
            cache,
        };
        let caps = c.request(
            "initialize",
            json!({"processId": null, "rootUri": null, "capabilities": {}}),
        );
        assert!(
            caps["capabilities"]["hoverProvider"]
                .as_bool()
                .unwrap_or(false),
            "{caps}"
        );
        c.notify("initialized", json!({}));
        c
    }

    fn send(&mut self, v: Value) {
        let body = v.to_string();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).expect("write");
        self.stdin.flush().expect("flush");
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({"jsonrpc": "2.0", "method": method, "params": params}));
    }

    fn receive(&mut self, deadline: Instant) -> Value {
        let left = deadline.saturating_duration_since(Instant::now());
        self.incoming
            .recv_timeout(left)
            .expect("the server answers in time")
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        self.send(json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}));
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let v = self.receive(deadline);
            if v["id"] == json!(id) {
                assert!(v.get("error").is_none(), "{method} failed: {v}");
                return v["result"].clone();
            }
            self.seen.push(v);
        }
    }

    /// The next diagnostics published for `uri`.
    fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        let is_ours = |v: &Value| {
            v["method"] == "textDocument/publishDiagnostics" && v["params"]["uri"] == uri
        };
        if let Some(i) = self.seen.iter().position(is_ours) {
            let v = self.seen.remove(i);
            return v["params"]["diagnostics"]
                .as_array()
                .cloned()
                .unwrap_or_default();
        }
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let v = self.receive(deadline);
            if is_ours(&v) {
                return v["params"]["diagnostics"]
                    .as_array()
                    .cloned()
                    .unwrap_or_default();
            }
            self.seen.push(v);
        }
    }

    fn stop(mut self) {
        self.request("shutdown", Value::Null);
        self.notify("exit", Value::Null);
        let deadline = Instant::now() + TIMEOUT;
        loop {
            if let Some(status) = self.child.try_wait().expect("wait") {
                assert!(status.success(), "the server exited with {status}");
                let _ = std::fs::remove_dir_all(&self.cache);
                return;
            }
            assert!(Instant::now() < deadline, "the server did not exit");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

const URI: &str = "file:///tmp/rewardc-lsp-test/reach.reward";

const BROKEN: &str = "reward reach
input achieved: vec3 from achieved_goal
input goal: vec3 from desired_goal
param threshold = 0.05
let d = dist(achieved, gaol)
term sparse = if d < threshold then 0 else -1
";

const FIXED: &str = "reward reach
input achieved: vec3 in vec3(0, 0, 0) .. vec3(1, 1, 1) from achieved_goal
input goal: vec3 in vec3(0, 0, 0) .. vec3(1, 1, 1) from desired_goal
param threshold = 0.05
let d = dist(achieved,goal)
success d < threshold
term sparse = if success then 0 else -1
";

fn at(line: u32, character: u32) -> Value {
    json!({"textDocument": {"uri": URI}, "position": {"line": line, "character": character}})
}

/// What `rewardc check --format json` reports for `text`.
fn check_json(text: &str) -> Vec<Value> {
    let dir = std::env::temp_dir().join(format!("rewardc-lsp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("reach.reward");
    std::fs::write(&path, text).expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_rewardc"))
        .args(["check", "--format", "json"])
        .arg(&path)
        .output()
        .expect("run rewardc check");
    serde_json::from_slice::<Vec<Value>>(&out.stdout).expect("check's JSON")
}

#[test]
fn an_editing_session() {
    let mut c = Client::start();
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": URI, "languageId": "reward", "version": 1, "text": BROKEN}}),
    );

    // The errors of `rewardc check`, with their codes and where they are.
    let diags = c.diagnostics(URI);
    let expected = check_json(BROKEN);
    assert!(!expected.is_empty());
    let codes = |ds: &[Value], key: &str| -> Vec<String> {
        ds.iter()
            .map(|d| d[key].as_str().unwrap_or("").to_string())
            .collect()
    };
    assert_eq!(codes(&diags, "code"), codes(&expected, "code"), "{diags:?}");
    // Around the error, what checked keeps its type (a param its default,
    // an input its type on a use); the let with the error has none.
    let mut hover = |line: u32, character: u32| -> String {
        let v = c.request("textDocument/hover", at(line, character));
        v["contents"]["value"]
            .as_str()
            .expect("markdown")
            .to_string()
    };
    let text = hover(3, 8);
    assert!(
        text.contains("param `threshold`: `scalar` (width 1)")
            && text.contains("default: `{\"scalar\":0.05}`"),
        "{text}"
    );
    let text = hover(4, 15);
    assert!(
        text.contains("input `achieved`: `vec3` (width 3)"),
        "{text}"
    );
    let text = hover(4, 4);
    assert!(text.ends_with("let `d`\n"), "{text}");
    let unknown = &diags[0];
    assert_eq!(unknown["severity"], 1);
    assert_eq!(unknown["source"], "rewardc");
    assert_eq!(
        unknown["range"]["start"],
        json!({"line": 4, "character": 23})
    );
    assert!(
        unknown["message"].as_str().unwrap().contains("`gaol`"),
        "{unknown}"
    );
    // The code links its page on the documentation site, the address
    // `rewardc explain` prints under the page; nothing is written to the
    // server's cache directory.
    let code = unknown["code"].as_str().unwrap();
    let href = unknown["codeDescription"]["href"]
        .as_str()
        .expect("a link to the page");
    assert_eq!(
        href,
        format!("{}codes/{code}.html", rewardc::diagnostics::DOCS_URL)
    );
    let explain = Command::new(env!("CARGO_BIN_EXE_rewardc"))
        .args(["explain", code])
        .output()
        .expect("run rewardc explain");
    assert!(explain.status.success());
    let explain = String::from_utf8(explain.stdout).unwrap();
    assert!(
        explain.trim_end().ends_with(&format!(" {href}")),
        "{explain}"
    );
    assert!(!c.cache.exists(), "the server wrote to its cache directory");

    // Fixed by an edit: the errors go (debounced), the lints of `check` remain.
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": URI, "version": 2}, "contentChanges": [{"text": FIXED}]}),
    );
    let diags = c.diagnostics(URI);
    assert!(diags.iter().all(|d| d["severity"] != 1), "{diags:?}");
    assert_eq!(codes(&diags, "code"), codes(&check_json(FIXED), "code"));

    // Hover on a use of `d`: its declaration, type and computed range.
    let hover = c.request("textDocument/hover", at(5, 8));
    let text = hover["contents"]["value"].as_str().expect("markdown");
    assert!(text.contains("let d = dist(achieved,goal)"), "{text}");
    assert!(text.contains("`scalar` (width 1)"), "{text}");
    assert!(text.contains("computed range: [0, "), "{text}");
    // On an input: its source and declared range.
    let text = c.request("textDocument/hover", at(1, 8))["contents"]["value"].clone();
    let text = text.as_str().unwrap();
    assert!(
        text.contains("`vec3` (width 3)") && text.contains("source: `achieved_goal`"),
        "{text}"
    );
    assert!(
        text.contains("declared range: `vec3(0, 0, 0) .. vec3(1, 1, 1)`"),
        "{text}"
    );
    // On a built-in: its signature and doc line.
    let text = c.request("textDocument/hover", at(4, 9))["contents"]["value"].clone();
    assert!(text.as_str().unwrap().contains("dist(a, b)"), "{text}");

    // Definition of `goal` in `dist(achieved,goal)` is its input.
    let def = c.request("textDocument/definition", at(4, 23));
    assert_eq!(
        def["range"]["start"],
        json!({"line": 2, "character": 6}),
        "{def}"
    );
    let refs = c.request(
        "textDocument/references",
        json!({"textDocument": {"uri": URI}, "position": {"line": 3, "character": 8}, "context": {"includeDeclaration": true}}),
    );
    assert_eq!(refs.as_array().map(Vec::len), Some(2), "{refs}");
    let rename = c.request(
        "textDocument/rename",
        json!({"textDocument": {"uri": URI}, "position": {"line": 4, "character": 4}, "newName": "distance"}),
    );
    assert_eq!(
        rename["changes"][URI].as_array().map(Vec::len),
        Some(2),
        "{rename}"
    );

    // Completion offers declared names, built-ins with signatures, sources.
    let items = c.request(
        "textDocument/completion",
        json!({"textDocument": {"uri": URI}, "position": {"line": 6, "character": 0}}),
    );
    let items = items.as_array().expect("a list");
    let find = |label: &str| items.iter().find(|i| i["label"] == label).cloned();
    assert!(find("threshold").is_some());
    assert_eq!(find("clamp").expect("clamp")["detail"], "clamp(x, lo, hi)");
    assert!(find("observation[").is_some() && find("info.").is_some());
    assert!(find("prev.observation[").is_some() && find("prev.achieved_goal").is_some());
    assert!(find("gaussian").is_some() && find("vec3").is_some());

    // Formatting is `rewardc fmt`.
    let edits = c.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": URI}, "options": {"tabSize": 4, "insertSpaces": true}}),
    );
    let edits = edits.as_array().expect("edits");
    assert_eq!(edits.len(), 1);
    assert_eq!(edits[0]["newText"], rewardc_fmt::format(FIXED).unwrap());
    assert!(edits[0]["newText"]
        .as_str()
        .unwrap()
        .contains("dist(achieved, goal)"));

    // Semantic tokens: five numbers per token, one token per keyword at least.
    let tokens = c.request(
        "textDocument/semanticTokens/full",
        json!({"textDocument": {"uri": URI}}),
    );
    let data = tokens["data"].as_array().expect("data");
    assert_eq!(data.len() % 5, 0);
    assert!(data.len() / 5 > 40, "{}", data.len());

    c.stop();
}

#[test]
fn a_file_that_does_not_parse_gets_its_syntax_error() {
    let mut c = Client::start();
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": URI, "languageId": "reward", "version": 1, "text": "reward r\nlet = 1\n"}}),
    );
    let diags = c.diagnostics(URI);
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert_eq!(diags[0]["code"], "E0001");
    assert_eq!(diags[0]["range"]["start"]["line"], 1);
    c.stop();
}
