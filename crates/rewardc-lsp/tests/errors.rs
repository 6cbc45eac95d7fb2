//! The server in a file with one error: every other declaration keeps its
//! type, width and computed range in hover, and definition, references,
//! rename, completion and semantic tokens keep working.
//!
//! Each file in `tests/errors/` is one case. Its leading comments say what
//! to expect, written by hand from the language's rules:
//!
//! - `# error CODE at TEXT`: the file's only diagnostic, an error with this
//!   code starting where TEXT first occurs in the code (at the `|` in TEXT,
//!   when it has one, so that TEXT can give context);
//! - `# hover NAME: HEADER | computed range: RANGE`: hover on the
//!   declaration of NAME (`NAME#2` for its second declaration) says HEADER
//!   (`let \`gap\`: \`vec4\` (width 4)`, or only `let \`gap\`` when the checker
//!   knows nothing of it) and, for a let or term with a type, RANGE; every
//!   declaration of the file has one such line;
//! - `# fix OLD => NEW` (optional): with OLD replaced by NEW the file has no
//!   error, and each declaration the error file knows the type of hovers
//!   exactly as it does there.

use lsp_server::{Connection, Message, Notification, Request, RequestId};
use rewardc_diagnostics::SourceFile;
use rewardc_lsp::Outcome;
use serde_json::{json, Value};
use std::path::Path;
use std::time::Duration;

/// The front end `rewardc lsp` is given: parse, check, lint.
fn compile(name: &str, text: &str) -> Outcome {
    let source = SourceFile::new(name, text);
    let file = rewardc_syntax::parse(text).map_err(|d| vec![d])?;
    let checked = rewardc_check::check(&file, &source)?;
    let warnings = rewardc_analysis::lint(&file, &checked, &source);
    Ok((checked, warnings))
}

const URI: &str = "file:///cases/case.reward";
const TIMEOUT: Duration = Duration::from_secs(30);

struct Client {
    conn: Connection,
    server: Option<std::thread::JoinHandle<()>>,
    next_id: i32,
}

impl Client {
    fn start() -> Client {
        let (server, conn) = Connection::memory();
        let handle = std::thread::spawn(move || {
            rewardc_lsp::serve(&server, compile).expect("the server runs");
        });
        let mut c = Client {
            conn,
            server: Some(handle),
            next_id: 0,
        };
        c.request(
            "initialize",
            json!({"processId": null, "rootUri": null, "capabilities": {}}),
        );
        c.notify("initialized", json!({}));
        c
    }

    fn notify(&self, method: &str, params: Value) {
        self.conn
            .sender
            .send(Message::Notification(Notification::new(
                method.into(),
                params,
            )))
            .expect("send");
    }

    fn request(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = RequestId::from(self.next_id);
        self.conn
            .sender
            .send(Message::Request(Request::new(
                id.clone(),
                method.into(),
                params,
            )))
            .expect("send");
        loop {
            match self.conn.receiver.recv_timeout(TIMEOUT).expect("an answer") {
                Message::Response(r) if r.id == id => {
                    assert!(r.error.is_none(), "{method}: {:?}", r.error);
                    return r.result.unwrap_or(Value::Null);
                }
                _ => {}
            }
        }
    }

    /// Opens `text` and returns the diagnostics published for it.
    fn open(&mut self, text: &str, version: i32) -> Vec<Value> {
        self.notify(
            "textDocument/didOpen",
            json!({"textDocument": {"uri": URI, "languageId": "reward", "version": version, "text": text}}),
        );
        loop {
            match self
                .conn
                .receiver
                .recv_timeout(TIMEOUT)
                .expect("diagnostics")
            {
                Message::Notification(n) if n.method == "textDocument/publishDiagnostics" => {
                    return n.params["diagnostics"]
                        .as_array()
                        .cloned()
                        .unwrap_or_default();
                }
                _ => {}
            }
        }
    }

    fn close(&self) {
        self.notify(
            "textDocument/didClose",
            json!({"textDocument": {"uri": URI}}),
        );
    }

    fn hover(&mut self, at: (u32, u32)) -> String {
        let v = self.request("textDocument/hover", position(at));
        v["contents"]["value"]
            .as_str()
            .unwrap_or_else(|| panic!("no hover at {at:?}: {v}"))
            .to_string()
    }

    fn stop(mut self) {
        self.request("shutdown", Value::Null);
        self.notify("exit", Value::Null);
        self.server
            .take()
            .unwrap()
            .join()
            .expect("the server stops");
    }
}

fn position((line, character): (u32, u32)) -> Value {
    json!({"textDocument": {"uri": URI}, "position": {"line": line, "character": character}})
}

/// The (line, column) of byte `offset` (the cases are ASCII).
fn line_col(text: &str, offset: usize) -> (u32, u32) {
    let before = &text[..offset];
    let line = before.matches('\n').count();
    let col = offset - before.rfind('\n').map_or(0, |i| i + 1);
    (line as u32, col as u32)
}

/// A declaration of the case: its keyword, name, which declaration of the
/// name it is (1, 2, ...) and where its name is.
struct Declared {
    keyword: String,
    name: String,
    nth: usize,
    at: usize,
}

const KEYWORDS: &[&str] = &["input", "param", "let", "term", "shaping"];

fn declarations(text: &str) -> Vec<Declared> {
    let mut out: Vec<Declared> = Vec::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        let mut words = line.split(|c: char| !(c.is_alphanumeric() || c == '_'));
        if let (Some(k), Some(name)) = (words.next(), words.next()) {
            if KEYWORDS.contains(&k) && !name.is_empty() {
                let nth = 1 + out.iter().filter(|d| d.name == name).count();
                out.push(Declared {
                    keyword: k.to_string(),
                    name: name.to_string(),
                    nth,
                    at: start + k.len() + 1,
                });
            }
        }
        start += line.len();
    }
    out
}

/// Every whole-word occurrence of `name` in the code (not in comments),
/// and whether it is where a declaration names it.
fn occurrences(text: &str, name: &str) -> Vec<usize> {
    let mut out = Vec::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        let code = &line[..line.find('#').unwrap_or(line.len())];
        let is_word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
        for (i, _) in code.match_indices(name) {
            let before = code[..i].chars().next_back();
            let after = code[i + name.len()..].chars().next();
            // A field (`.x`), a call or a source is not a use of the name.
            let field = before == Some('.');
            let call = after == Some('(');
            let source = code[..i].trim_end().ends_with("from");
            if !is_word(before) && !is_word(after) && !field && !call && !source {
                out.push(start + i);
            }
        }
        start += line.len();
    }
    out
}

/// Where `pattern` (with an optional `|` marking the spot) first occurs in
/// the code lines of `text`.
fn find_in_code(text: &str, pattern: &str) -> usize {
    let (before, after) = pattern.split_once('|').unwrap_or(("", pattern));
    let whole = format!("{before}{after}");
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        if !line.starts_with('#') {
            if let Some(i) = line.find(&whole) {
                return start + i + before.len();
            }
        }
        start += line.len();
    }
    panic!("`{whole}` is not in the code");
}

struct Expect {
    code: String,
    at: String,
    hovers: Vec<(String, String, Option<String>)>,
    fix: Option<(String, String)>,
}

fn expectations(text: &str) -> Expect {
    let mut e = Expect {
        code: String::new(),
        at: String::new(),
        hovers: Vec::new(),
        fix: None,
    };
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# error ") {
            let (code, at) = rest.split_once(" at ").expect("`# error CODE at TEXT`");
            e.code = code.to_string();
            e.at = at.to_string();
        } else if let Some(rest) = line.strip_prefix("# hover ") {
            let (name, said) = rest.split_once(": ").expect("`# hover NAME: TEXT`");
            let (header, range) = match said.split_once(" | computed range: ") {
                Some((h, r)) => (h.to_string(), Some(r.to_string())),
                None => (said.to_string(), None),
            };
            e.hovers.push((name.to_string(), header, range));
        } else if let Some(rest) = line.strip_prefix("# fix ") {
            let (old, new) = rest.split_once(" => ").expect("`# fix OLD => NEW`");
            e.fix = Some((old.to_string(), new.to_string()));
        }
    }
    assert!(!e.code.is_empty(), "no `# error` line");
    e
}

/// The paragraphs of a hover after its code block.
fn paragraphs(hover: &str) -> Vec<String> {
    let after = hover
        .rsplit_once("```\n")
        .map_or(hover, |(_, rest)| rest)
        .trim();
    after.split("\n\n").map(|p| p.trim().to_string()).collect()
}

/// The semantic token type names of the tokens starting at each position.
fn semantic_types(c: &mut Client) -> Vec<((u32, u32), String)> {
    let caps = c.request(
        "textDocument/semanticTokens/full",
        json!({"textDocument": {"uri": URI}}),
    );
    let data: Vec<u32> = caps["data"]
        .as_array()
        .expect("data")
        .iter()
        .map(|v| v.as_u64().unwrap() as u32)
        .collect();
    // The legend's order, as the server announces it.
    let legend = [
        "keyword",
        "type",
        "number",
        "comment",
        "function",
        "variable",
        "parameter",
        "property",
        "operator",
        "namespace",
        "enumMember",
    ];
    let (mut line, mut col) = (0, 0);
    data.chunks(5)
        .map(|t| {
            line += t[0];
            col = if t[0] == 0 { col + t[1] } else { t[1] };
            ((line, col), legend[t[3] as usize].to_string())
        })
        .collect()
}

fn run_case(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let expect = expectations(&text);
    let decls = declarations(&text);
    let mut c = Client::start();

    // The one error, where the case says.
    let diags = c.open(&text, 1);
    assert_eq!(diags.len(), 1, "{diags:#?}");
    assert_eq!(diags[0]["severity"], 1);
    assert_eq!(diags[0]["code"], expect.code.as_str(), "{diags:#?}");
    let (line, character) = line_col(&text, find_in_code(&text, &expect.at));
    assert_eq!(
        diags[0]["range"]["start"],
        json!({"line": line, "character": character}),
        "{diags:#?}"
    );

    // Every declaration has its hover line, and every hover line its declaration.
    let key = |d: &Declared| {
        if d.nth == 1 {
            d.name.clone()
        } else {
            format!("{}#{}", d.name, d.nth)
        }
    };
    let keys: Vec<String> = decls.iter().map(key).collect();
    let mut said: Vec<String> = expect.hovers.iter().map(|h| h.0.clone()).collect();
    said.sort();
    let mut sorted = keys.clone();
    sorted.sort();
    assert_eq!(sorted, said, "a `# hover` line per declaration");

    let legend_of = |keyword: &str| {
        if keyword == "param" {
            "parameter"
        } else {
            "variable"
        }
    };
    let tokens = semantic_types(&mut c);
    let items = c.request(
        "textDocument/completion",
        json!({"textDocument": {"uri": URI}, "position": {"line": 0, "character": 0}}),
    );
    let items = items.as_array().expect("completion items").clone();
    let mut hovers = Vec::new();
    for (name, header, range) in &expect.hovers {
        let d = &decls[keys.iter().position(|k| k == name).unwrap()];
        let at = line_col(&text, d.at);
        let hover = c.hover(at);
        let ps = paragraphs(&hover);
        assert_eq!(&ps[0], header, "hover on `{name}`:\n{hover}");
        let computed: Vec<&String> = ps
            .iter()
            .filter(|p| p.starts_with("computed range: "))
            .collect();
        match range {
            Some(r) => assert_eq!(
                computed,
                [&format!(
                    "computed range: {r} (interval analysis over the inputs' declared ranges)"
                )],
                "hover on `{name}`:\n{hover}"
            ),
            None => assert!(computed.is_empty(), "hover on `{name}`:\n{hover}"),
        }
        let typed = header.contains(": `");
        hovers.push((name.clone(), typed, hover.clone()));

        // Completion offers it, with its type when the checker knows it.
        let detail = match header.split_once(": `") {
            Some((_, ty)) => format!("{} {}: {}", d.keyword, d.name, &ty[..ty.find('`').unwrap()]),
            None => format!("{} {}", d.keyword, d.name),
        };
        assert!(
            items
                .iter()
                .any(|i| i["label"] == d.name.as_str() && i["detail"] == detail.as_str()),
            "no completion `{}` with detail `{detail}`",
            d.name
        );

        // Its declaration is highlighted as what it declares.
        let ty = &tokens.iter().find(|(p, _)| *p == at).expect("a token").1;
        assert_eq!(ty, legend_of(&d.keyword), "semantic token of `{name}`");
    }

    // Uses resolve to the first declaration of their name (a declaration
    // to itself): definition, hover, references, rename, semantic tokens.
    for d in decls.iter().filter(|d| d.nth == 1) {
        let sites = occurrences(&text, &d.name);
        let first = line_col(&text, d.at);
        let decl_hover = c.hover(first);
        for &site in &sites {
            let at = line_col(&text, site);
            let own = decls.iter().find(|o| o.name == d.name && o.at == site);
            let target = own.map_or(first, |o| line_col(&text, o.at));
            let def = c.request("textDocument/definition", position(at));
            assert_eq!(
                def["range"]["start"],
                json!({"line": target.0, "character": target.1}),
                "definition of `{}` at {at:?}: {def}",
                d.name
            );
            if own.is_none() {
                assert_eq!(c.hover(at), decl_hover, "hover on a use of `{}`", d.name);
            }
            let ty = &tokens.iter().find(|(p, _)| *p == at).expect("a token").1;
            assert_eq!(ty, legend_of(&d.keyword), "semantic token at {at:?}");
        }
        let n_refs = sites
            .iter()
            .filter(|&&s| {
                decls
                    .iter()
                    .all(|o| o.at != s || o.nth == 1 || o.name != d.name)
            })
            .count();
        let mut params = position(first);
        params["context"] = json!({"includeDeclaration": true});
        let refs = c.request("textDocument/references", params);
        assert_eq!(
            refs.as_array().map(Vec::len),
            Some(n_refs),
            "references of `{}`: {refs}",
            d.name
        );
        let mut params = position(first);
        params["newName"] = json!(format!("{}_renamed", d.name));
        let edits = c.request("textDocument/rename", params);
        assert_eq!(
            edits["changes"][URI].as_array().map(Vec::len),
            Some(n_refs),
            "rename of `{}`: {edits}",
            d.name
        );
    }
    c.close();

    // Without the error, the declarations the error file knows hover alike.
    if let Some((old, new)) = &expect.fix {
        let at = find_in_code(&text, old);
        let fixed = format!("{}{new}{}", &text[..at], &text[at + old.len()..]);
        let diags = c.open(&fixed, 2);
        assert!(
            diags.iter().all(|d| d["severity"] != 1),
            "the fix leaves errors: {diags:#?}"
        );
        let fixed_decls = declarations(&fixed);
        for (name, typed, hover) in &hovers {
            let Some(d) = fixed_decls.iter().find(|d| &key(d) == name) else {
                continue;
            };
            let again = c.hover(line_col(&fixed, d.at));
            let shift = |h: &str| h.replace(old.as_str(), new.as_str());
            if *typed {
                assert_eq!(again, shift(hover), "`{name}` with and without the error");
            }
        }
    }
    c.stop();
}

#[test]
fn every_declaration_that_checks_keeps_its_facts() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/errors");
    let mut cases: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "reward"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 10, "{cases:?}");
    let mut failed = Vec::new();
    for case in &cases {
        let name = case.file_name().unwrap().to_string_lossy().to_string();
        if let Err(e) = std::panic::catch_unwind(|| run_case(case)) {
            let why = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failed.push(format!("{name}: {why}"));
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n\n"));
}
