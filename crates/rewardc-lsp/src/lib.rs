//! `rewardc lsp`: a language server over stdio.
//!
//! It runs the compiler's own pipeline (the function `rewardc check` uses,
//! handed in as [`Compile`]) on every open file, so the editor shows
//! exactly what `rewardc check` prints: errors and lints with their codes,
//! each linked to its explanation page on the documentation site (see
//! `pages`). On top of the tokens (`rewardc_fmt::lex`) and the parser's
//! declarations it answers hover
//! (declaration, type and width, source, declared and computed ranges,
//! built-in signatures), go to definition, references, rename, completion,
//! formatting (`rewardc fmt`) and semantic tokens. In a file with errors,
//! types and computed ranges come from what the checker knows of it
//! (`rewardc_check::Partial`): every declaration that neither has an error
//! nor reads one keeps them, as in the file without the error.

mod document;
mod pages;

use document::{Decl, Document};
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use lsp_types::*;
use pages::Pages;
use rewardc_check::Checked;
use rewardc_diagnostics::{Diagnostic as RDiagnostic, Severity};
use rewardc_fmt::lex::TokenKind;
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// What compiling a file gives: the checked program and its lints, or
/// every diagnostic (as `rewardc check` reports them).
pub type Outcome = Result<(Checked, Vec<RDiagnostic>), Vec<RDiagnostic>>;
/// The compiler's front end: `(file name, text) -> Outcome`.
pub type Compile = fn(&str, &str) -> Outcome;

/// How long the text must rest after a change before it is checked again.
const DEBOUNCE: Duration = Duration::from_millis(150);

/// `tolerance`'s sigmoid names: bare words, not names in scope.
const SIGMOIDS: &[&str] = &[
    "gaussian",
    "hyperbolic",
    "long_tail",
    "reciprocal",
    "cosine",
    "linear",
    "quadratic",
    "tanh_squared",
];
/// The sources an input may come `from`, as completions insert them.
const SOURCES: &[(&str, &str)] = &[
    (
        "observation[",
        "a slice `observation[A:B]` of the observation",
    ),
    ("action[", "a slice `action[A:B]` of the action"),
    (
        "achieved_goal",
        "the goal the agent achieved (goal-conditioned environments)",
    ),
    (
        "desired_goal",
        "the goal to reach (goal-conditioned environments)",
    ),
    ("info.", "a value `info.NAME` of the step's info dictionary"),
    (
        "prev.observation[",
        "a slice `prev.observation[A:B]` of the observation before the step",
    ),
    (
        "prev.achieved_goal",
        "the goal the agent had achieved before the step",
    ),
    (
        "prev.action[",
        "a slice `prev.action[A:B]` of the action of the step before (zeros, or the input's `init`, at an episode's start)",
    ),
    (
        "episode.step",
        "the transition's index in its episode: 0 for the first (scalar)",
    ),
    (
        "episode.terminated",
        "whether the episode ends at this transition in a terminal state (bool)",
    ),
    (
        "episode.truncated",
        "whether the episode is cut at this transition, e.g. by a time limit (bool)",
    ),
];
/// What `prev.` in a source means, for hover.
const PREV: &str = "`prev.`: read before the step (`prev.observation[A:B]`, `prev.achieved_goal`), or the action of the step before (`prev.action[A:B]`)";
/// The words that declare or read what persists across steps, for hover
/// (`next` is reserved; the others are keywords only where they stand).
const MEMORY_WORDS: &[(&str, &str)] = &[
    ("state", "`state NAME: TYPE init EXPR next EXPR`: a value kept across the steps of an episode; `init` at its start, `next` after each step"),
    ("init", "`init EXPR`: the value of a `state` (or a `prev.action` input) at an episode's start; constants and params only"),
    ("next", "`next EXPR` updates a `state`; `next.NAME` reads a state's value after this step's update (`NAME` alone: before it)"),
    ("machine", "`machine NAME { stage ... FROM -> TO when GUARD ... }`: a reward machine; its reward is the term `NAME`, `NAME.STAGE` whether it is in a stage"),
    ("stage", "`stage NAME [pays EXPR]`: a stage of a machine (the first is where it starts), paying EXPR on each step it is in it"),
    ("when", "`FROM -> TO when GUARD`: the edge is taken when GUARD holds (the first such edge, in file order)"),
    ("pays", "`pays EXPR`: what a stage pays on each step in it, or an edge when it is taken"),
];
const TYPES: &[(&str, &str)] = &[
    ("scalar", "a number (f64)"),
    ("bool", "true or false"),
    ("vec3", "a vector of 3 numbers"),
];

const TOKEN_TYPES: &[SemanticTokenType] = &[
    SemanticTokenType::KEYWORD,
    SemanticTokenType::TYPE,
    SemanticTokenType::NUMBER,
    SemanticTokenType::COMMENT,
    SemanticTokenType::FUNCTION,
    SemanticTokenType::VARIABLE,
    SemanticTokenType::PARAMETER,
    SemanticTokenType::PROPERTY,
    SemanticTokenType::OPERATOR,
    SemanticTokenType::NAMESPACE,
    SemanticTokenType::ENUM_MEMBER,
];

fn token_type(t: SemanticTokenType) -> u32 {
    TOKEN_TYPES
        .iter()
        .position(|x| *x == t)
        .expect("a type of the legend") as u32
}

/// Runs the server on stdin/stdout until the client exits; returns the
/// process exit code.
pub fn run_stdio(compile: Compile) -> i32 {
    let (connection, io) = Connection::stdio();
    let result = serve(&connection, compile);
    drop(connection);
    let joined = io.join();
    match (result, joined) {
        (Ok(()), Ok(())) => 0,
        (Err(e), _) => {
            eprintln!("error: the language server stopped: {e}");
            1
        }
        (_, Err(e)) => {
            eprintln!("error: the language server's input or output failed: {e}");
            1
        }
    }
}

fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        position_encoding: Some(PositionEncodingKind::UTF16),
        text_document_sync: Some(TextDocumentSyncCapability::Kind(TextDocumentSyncKind::FULL)),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        references_provider: Some(OneOf::Left(true)),
        rename_provider: Some(OneOf::Right(RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: Default::default(),
        })),
        completion_provider: Some(CompletionOptions {
            trigger_characters: Some(vec![".".into(), "(".into()]),
            ..Default::default()
        }),
        document_formatting_provider: Some(OneOf::Left(true)),
        semantic_tokens_provider: Some(SemanticTokensServerCapabilities::SemanticTokensOptions(
            SemanticTokensOptions {
                legend: SemanticTokensLegend {
                    token_types: TOKEN_TYPES.to_vec(),
                    token_modifiers: vec![],
                },
                full: Some(SemanticTokensFullOptions::Bool(true)),
                range: None,
                work_done_progress_options: Default::default(),
            },
        )),
        ..Default::default()
    }
}

struct Server<'a> {
    connection: &'a Connection,
    compile: Compile,
    docs: HashMap<String, Document>,
    /// Documents changed since they were last checked, and when.
    pending: HashMap<String, (Uri, String, i32, Instant)>,
    /// The explanation pages the diagnostics' codes link to.
    pages: Pages,
}

/// Serves one client on `connection`.
pub fn serve(connection: &Connection, compile: Compile) -> Result<(), Box<dyn std::error::Error>> {
    let (id, _params) = connection.initialize_start()?;
    connection.initialize_finish(
        id,
        serde_json::json!({
            "capabilities": serde_json::to_value(capabilities())?,
            "serverInfo": {"name": "rewardc", "version": env!("CARGO_PKG_VERSION")},
        }),
    )?;
    let mut server = Server {
        connection,
        compile,
        docs: HashMap::new(),
        pending: HashMap::new(),
        pages: Pages::on_site(),
    };
    loop {
        let next = server.pending.values().map(|p| p.3 + DEBOUNCE).min();
        let msg = match next {
            Some(deadline) => {
                let wait = deadline.saturating_duration_since(Instant::now());
                match connection.receiver.recv_timeout(wait) {
                    Ok(m) => Some(m),
                    Err(crossbeam_timeout) if crossbeam_timeout.is_timeout() => None,
                    Err(_) => return Ok(()),
                }
            }
            None => match connection.receiver.recv() {
                Ok(m) => Some(m),
                Err(_) => return Ok(()),
            },
        };
        match msg {
            None => server.flush_pending(false)?,
            Some(Message::Request(req)) => {
                if connection.handle_shutdown(&req)? {
                    return Ok(());
                }
                // Answers are about the latest text.
                server.flush_pending(true)?;
                let resp = server.request(req);
                connection.sender.send(Message::Response(resp))?;
            }
            Some(Message::Notification(n)) => server.notification(n)?,
            Some(Message::Response(_)) => {}
        }
    }
}

impl Server<'_> {
    fn notification(&mut self, n: Notification) -> Result<(), Box<dyn std::error::Error>> {
        match n.method.as_str() {
            notification::DidOpenTextDocument::METHOD => {
                let p: DidOpenTextDocumentParams = serde_json::from_value(n.params)?;
                let uri = p.text_document.uri;
                let name = file_name(&uri);
                let doc = Document::new(
                    p.text_document.text,
                    p.text_document.version,
                    self.compile,
                    &name,
                );
                self.publish(&uri, &doc)?;
                self.docs.insert(uri.as_str().to_string(), doc);
            }
            notification::DidChangeTextDocument::METHOD => {
                let p: DidChangeTextDocumentParams = serde_json::from_value(n.params)?;
                // Full sync: the last change holds the whole text.
                if let Some(change) = p.content_changes.into_iter().last() {
                    let key = p.text_document.uri.as_str().to_string();
                    self.pending.insert(
                        key,
                        (
                            p.text_document.uri,
                            change.text,
                            p.text_document.version,
                            Instant::now(),
                        ),
                    );
                }
            }
            notification::DidCloseTextDocument::METHOD => {
                let p: DidCloseTextDocumentParams = serde_json::from_value(n.params)?;
                let key = p.text_document.uri.as_str().to_string();
                self.docs.remove(&key);
                self.pending.remove(&key);
                self.send_diagnostics(p.text_document.uri, Vec::new(), None)?;
            }
            _ => {}
        }
        Ok(())
    }

    /// Checks the documents whose changes have rested (all of them when
    /// `all`) and publishes their diagnostics.
    fn flush_pending(&mut self, all: bool) -> Result<(), Box<dyn std::error::Error>> {
        let now = Instant::now();
        let ready: Vec<String> = self
            .pending
            .iter()
            .filter(|(_, p)| all || now >= p.3 + DEBOUNCE)
            .map(|(k, _)| k.clone())
            .collect();
        for key in ready {
            let Some((uri, text, version, _)) = self.pending.remove(&key) else {
                continue;
            };
            let name = file_name(&uri);
            match self.docs.get_mut(&key) {
                Some(doc) => doc.update(text, version, self.compile, &name),
                None => {
                    let doc = Document::new(text, version, self.compile, &name);
                    self.docs.insert(key.clone(), doc);
                }
            }
            self.publish(&uri, &self.docs[&key])?;
        }
        Ok(())
    }

    fn publish(&self, uri: &Uri, doc: &Document) -> Result<(), Box<dyn std::error::Error>> {
        let diags = doc
            .diagnostics
            .iter()
            .map(|d| to_lsp(d, doc, uri, &self.pages))
            .collect();
        self.send_diagnostics(uri.clone(), diags, Some(doc.version))
    }

    fn send_diagnostics(
        &self,
        uri: Uri,
        diagnostics: Vec<lsp_types::Diagnostic>,
        version: Option<i32>,
    ) -> Result<(), Box<dyn std::error::Error>> {
        let params = PublishDiagnosticsParams {
            uri,
            diagnostics,
            version,
        };
        self.connection
            .sender
            .send(Message::Notification(Notification::new(
                notification::PublishDiagnostics::METHOD.to_string(),
                params,
            )))?;
        Ok(())
    }

    fn request(&mut self, req: Request) -> Response {
        let id = req.id.clone();
        match self.answer(req) {
            Ok(value) => Response::new_ok(id, value),
            Err((code, message)) => Response::new_err(id, code as i32, message),
        }
    }

    fn doc(&self, uri: &Uri) -> Result<&Document, (ErrorCode, String)> {
        self.docs.get(uri.as_str()).ok_or_else(|| {
            (
                ErrorCode::InvalidParams,
                format!("`{}` is not open", uri.as_str()),
            )
        })
    }

    fn answer(&mut self, req: Request) -> Result<serde_json::Value, (ErrorCode, String)> {
        fn params<P: serde::de::DeserializeOwned>(req: Request) -> Result<P, (ErrorCode, String)> {
            serde_json::from_value(req.params)
                .map_err(|e| (ErrorCode::InvalidParams, format!("bad parameters: {e}")))
        }
        let json = |v: serde_json::Result<serde_json::Value>| {
            v.map_err(|e| (ErrorCode::InternalError, e.to_string()))
        };
        match req.method.as_str() {
            request::HoverRequest::METHOD => {
                let p: HoverParams = params(req)?;
                let pos = p.text_document_position_params;
                let doc = self.doc(&pos.text_document.uri)?;
                json(serde_json::to_value(hover(doc, doc.offset(pos.position))))
            }
            request::GotoDefinition::METHOD => {
                let p: GotoDefinitionParams = params(req)?;
                let pos = p.text_document_position_params;
                let doc = self.doc(&pos.text_document.uri)?;
                let target = symbol_at(doc, doc.offset(pos.position)).map(|d| {
                    GotoDefinitionResponse::Scalar(Location::new(
                        pos.text_document.uri.clone(),
                        doc.range(d.name_span),
                    ))
                });
                json(serde_json::to_value(target))
            }
            request::References::METHOD => {
                let p: ReferenceParams = params(req)?;
                let pos = p.text_document_position;
                let doc = self.doc(&pos.text_document.uri)?;
                let refs = symbol_at(doc, doc.offset(pos.position)).map(|d| {
                    doc.references(d)
                        .into_iter()
                        .filter(|s| p.context.include_declaration || *s != d.name_span)
                        .map(|s| Location::new(pos.text_document.uri.clone(), doc.range(s)))
                        .collect::<Vec<_>>()
                });
                json(serde_json::to_value(refs))
            }
            request::PrepareRenameRequest::METHOD => {
                let p: TextDocumentPositionParams = params(req)?;
                let doc = self.doc(&p.text_document.uri)?;
                let offset = doc.offset(p.position);
                let range = symbol_at(doc, offset).and_then(|_| {
                    doc.ident_at(offset)
                        .map(|i| PrepareRenameResponse::Range(doc.range(doc.tokens[i].span)))
                });
                json(serde_json::to_value(range))
            }
            request::Rename::METHOD => {
                let p: RenameParams = params(req)?;
                let pos = p.text_document_position;
                let doc = self.doc(&pos.text_document.uri)?;
                let new = p.new_name;
                let is_ident = new.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
                    && new.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
                if !is_ident || rewardc_syntax::KEYWORDS.contains(&new.as_str()) {
                    return Err((
                        ErrorCode::InvalidParams,
                        format!("`{new}` is not a name (letters, digits and `_`, not a keyword)"),
                    ));
                }
                if doc.decl(&new).is_some() {
                    return Err((
                        ErrorCode::InvalidParams,
                        format!("`{new}` is already declared"),
                    ));
                }
                let Some(d) = symbol_at(doc, doc.offset(pos.position)) else {
                    return Ok(serde_json::Value::Null);
                };
                let edits = doc
                    .references(d)
                    .into_iter()
                    .map(|s| TextEdit::new(doc.range(s), new.clone()))
                    .collect();
                // clippy sees interior mutability inside `Uri`; its hash and
                // equality are those of its text, which does not change.
                #[allow(clippy::mutable_key_type)]
                let mut changes = HashMap::new();
                changes.insert(pos.text_document.uri.clone(), edits);
                json(serde_json::to_value(WorkspaceEdit::new(changes)))
            }
            request::Completion::METHOD => {
                let p: CompletionParams = params(req)?;
                let doc = self.doc(&p.text_document_position.text_document.uri)?;
                json(serde_json::to_value(CompletionResponse::Array(
                    completions(doc),
                )))
            }
            request::Formatting::METHOD => {
                let p: DocumentFormattingParams = params(req)?;
                let doc = self.doc(&p.text_document.uri)?;
                match rewardc_fmt::format(&doc.text) {
                    Ok(text) if text == doc.text => {
                        json(serde_json::to_value(Vec::<TextEdit>::new()))
                    }
                    Ok(text) => {
                        let whole = Range::new(Position::new(0, 0), doc.position(doc.text.len()));
                        json(serde_json::to_value(vec![TextEdit::new(whole, text)]))
                    }
                    Err(d) => Err((
                        ErrorCode::RequestFailed,
                        format!("cannot format a file that does not parse: {}", d.message),
                    )),
                }
            }
            request::SemanticTokensFullRequest::METHOD => {
                let p: SemanticTokensParams = params(req)?;
                let doc = self.doc(&p.text_document.uri)?;
                json(serde_json::to_value(SemanticTokensResult::Tokens(
                    semantic_tokens(doc),
                )))
            }
            method => Err((
                ErrorCode::MethodNotFound,
                format!("`{method}` is not supported"),
            )),
        }
    }
}

fn file_name(uri: &Uri) -> String {
    let s = uri.as_str();
    s.strip_prefix("file://").unwrap_or(s).to_string()
}

fn to_lsp(d: &RDiagnostic, doc: &Document, uri: &Uri, pages: &Pages) -> lsp_types::Diagnostic {
    let range = d.primary_span().map_or(Range::default(), |s| doc.range(s));
    let mut message = d.message.clone();
    for note in &d.notes {
        message.push_str(&format!("\nnote: {note}"));
    }
    if let Some(help) = &d.help {
        message.push_str(&format!("\nhelp: {help}"));
    }
    let related: Vec<DiagnosticRelatedInformation> = d
        .labels
        .iter()
        .filter(|l| !l.primary)
        .map(|l| DiagnosticRelatedInformation {
            location: Location::new(uri.clone(), doc.range(l.span)),
            message: l.message.clone(),
        })
        .collect();
    let code = d.code.as_str();
    lsp_types::Diagnostic {
        range,
        severity: Some(match d.severity {
            Severity::Error => DiagnosticSeverity::ERROR,
            Severity::Warning => DiagnosticSeverity::WARNING,
            Severity::Note => DiagnosticSeverity::INFORMATION,
        }),
        code: Some(NumberOrString::String(code.to_string())),
        code_description: pages.link(code).map(|href| CodeDescription { href }),
        source: Some("rewardc".into()),
        message,
        related_information: (!related.is_empty()).then_some(related),
        tags: None,
        data: None,
    }
}

/// The declaration the name at `offset` refers to (or declares).
fn symbol_at(doc: &Document, offset: usize) -> Option<&Decl> {
    let i = doc.ident_at(offset)?;
    let span = doc.tokens[i].span;
    doc.decls
        .iter()
        .find(|d| d.name_span == span)
        .or_else(|| doc.resolve(i))
}

fn markdown(value: String) -> Hover {
    Hover {
        contents: HoverContents::Markup(MarkupContent {
            kind: MarkupKind::Markdown,
            value,
        }),
        range: None,
    }
}

fn hover(doc: &Document, offset: usize) -> Option<Hover> {
    let i = doc.ident_at(offset)?;
    let word = doc.token_text(&doc.tokens[i]).to_string();
    if let Some(d) = symbol_at(doc, offset) {
        let text = &doc.text[d.span.start..d.span.end];
        let mut out = format!("```reward\n{text}\n```\n\n");
        let (ty, computed) = doc.facts(d);
        let ty_text = ty
            .map(|t| format!("`{t}` (width {})", t.width()))
            .or_else(|| d.ty.as_ref().map(|t| format!("`{t}`")));
        out.push_str(&format!("{} `{}`", d.keyword, d.name));
        if let Some(t) = ty_text {
            out.push_str(&format!(": {t}"));
        }
        out.push('\n');
        if let Some(s) = &d.source {
            out.push_str(&format!("\nsource: `{s}`\n"));
        }
        if d.keyword == "input" {
            match &d.range {
                Some(r) => out.push_str(&format!("\ndeclared range: `{r}`\n")),
                None => out.push_str("\ndeclared range: none (unbounded)\n"),
            }
        }
        if d.keyword == "param" {
            if let Some(v) = doc.param_default(d) {
                out.push_str(&format!("\ndefault: `{v}`\n"));
            }
        }
        if let Some(c) = computed {
            out.push_str(&format!(
                "\ncomputed range: {c} (interval analysis over the inputs' declared ranges)\n"
            ));
        }
        return Some(markdown(out));
    }
    if doc.next_text(i) == Some("(") {
        if let Some(b) = rewardc_check::builtins()
            .into_iter()
            .find(|b| b.name == word)
        {
            return Some(markdown(format!(
                "```reward\n{}\n```\n\nbuilt-in: {}",
                b.signature, b.doc
            )));
        }
    }
    if SIGMOIDS.contains(&word.as_str()) {
        return Some(markdown(format!(
            "`{word}`: a sigmoid of `tolerance(x, lo, hi, margin, sigmoid, value_at_margin)`"
        )));
    }
    if word == "prev" && doc.next_text(i) == Some(".") {
        return Some(markdown(PREV.to_string()));
    }
    if let Some((_, what)) = MEMORY_WORDS.iter().find(|(w, _)| *w == word) {
        return Some(markdown(what.to_string()));
    }
    if let Some((_, what)) = SOURCES
        .iter()
        .find(|(s, _)| s.trim_end_matches(['[', '.']) == word)
    {
        return Some(markdown(format!("source `{word}`: {what}")));
    }
    None
}

fn completions(doc: &Document) -> Vec<CompletionItem> {
    let mut items = Vec::new();
    for d in &doc.decls {
        let (ty, _) = doc.facts(d);
        let kind = match d.keyword {
            "input" | "state" => CompletionItemKind::VARIABLE,
            "param" => CompletionItemKind::CONSTANT,
            _ => CompletionItemKind::FIELD,
        };
        let detail = match ty {
            Some(t) => format!("{} {}: {t}", d.keyword, d.name),
            None => format!("{} {}", d.keyword, d.name),
        };
        items.push(CompletionItem {
            label: d.name.clone(),
            kind: Some(kind),
            detail: Some(detail),
            ..Default::default()
        });
    }
    for b in rewardc_check::builtins() {
        items.push(CompletionItem {
            label: b.name.to_string(),
            kind: Some(CompletionItemKind::FUNCTION),
            detail: Some(b.signature.to_string()),
            documentation: Some(Documentation::String(b.doc.to_string())),
            insert_text: Some(format!("{}(", b.name)),
            ..Default::default()
        });
    }
    for (s, what) in SOURCES {
        items.push(CompletionItem {
            label: s.to_string(),
            kind: Some(CompletionItemKind::MODULE),
            detail: Some(what.to_string()),
            ..Default::default()
        });
    }
    for s in SIGMOIDS {
        items.push(CompletionItem {
            label: s.to_string(),
            kind: Some(CompletionItemKind::ENUM_MEMBER),
            detail: Some("a sigmoid of `tolerance`".into()),
            ..Default::default()
        });
    }
    for (t, what) in TYPES {
        items.push(CompletionItem {
            label: t.to_string(),
            kind: Some(CompletionItemKind::TYPE_PARAMETER),
            detail: Some(what.to_string()),
            ..Default::default()
        });
    }
    for k in rewardc_syntax::KEYWORDS {
        items.push(CompletionItem {
            label: k.to_string(),
            kind: Some(CompletionItemKind::KEYWORD),
            ..Default::default()
        });
    }
    for (k, what) in MEMORY_WORDS {
        if !rewardc_syntax::KEYWORDS.contains(k) {
            items.push(CompletionItem {
                label: k.to_string(),
                kind: Some(CompletionItemKind::KEYWORD),
                detail: Some(what.to_string()),
                ..Default::default()
            });
        }
    }
    items
}

fn semantic_tokens(doc: &Document) -> SemanticTokens {
    let mut data = Vec::new();
    let (mut line, mut col) = (0u32, 0u32);
    for (i, t) in doc.tokens.iter().enumerate() {
        let s = doc.token_text(t);
        let ty = match t.kind {
            TokenKind::Comment => SemanticTokenType::COMMENT,
            TokenKind::Number => SemanticTokenType::NUMBER,
            TokenKind::Keyword => SemanticTokenType::KEYWORD,
            TokenKind::Punct if matches!(s, "(" | ")" | "[" | "]" | "," | ":" | ".") => continue,
            TokenKind::Punct => SemanticTokenType::OPERATOR,
            TokenKind::Ident => {
                let prev = doc.prev_text(i);
                // `from prev.observation[...]`: both words name the source.
                let before = |n: usize| {
                    (0..n)
                        .try_fold(i, |j, _| doc.prev_code(j))
                        .map(|j| doc.token_text(&doc.tokens[j]))
                };
                let after_prev =
                    prev == Some(".") && before(2) == Some("prev") && before(3) == Some("from");
                if prev == Some(".") && !after_prev {
                    SemanticTokenType::PROPERTY
                } else if prev == Some("from") || after_prev {
                    SemanticTokenType::NAMESPACE
                } else if doc.next_text(i) == Some("(") {
                    SemanticTokenType::FUNCTION
                } else if let Some(d) = doc
                    .resolve(i)
                    .or_else(|| doc.decls.iter().find(|d| d.name_span == t.span))
                {
                    if d.keyword == "param" {
                        SemanticTokenType::PARAMETER
                    } else {
                        SemanticTokenType::VARIABLE
                    }
                } else if prev == Some(":") {
                    SemanticTokenType::TYPE
                } else if SIGMOIDS.contains(&s) {
                    SemanticTokenType::ENUM_MEMBER
                } else {
                    SemanticTokenType::VARIABLE
                }
            }
        };
        let start = doc.position(t.span.start);
        let length = s.encode_utf16().count() as u32;
        let delta_line = start.line - line;
        let delta_start = if delta_line == 0 {
            start.character - col
        } else {
            start.character
        };
        data.push(SemanticToken {
            delta_line,
            delta_start,
            length,
            token_type: token_type(ty),
            token_modifiers_bitset: 0,
        });
        line = start.line;
        col = start.character;
    }
    SemanticTokens {
        result_id: None,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A front end that reports nothing: these tests read tokens and declarations only.
    fn no_diagnostics(_: &str, _: &str) -> Outcome {
        Err(Vec::new())
    }

    const PREV_SOURCE: &str = "reward r\ninput o: vec3 from prev.observation[0:3]\nterm t = o.x\n";

    fn doc() -> Document {
        Document::new(PREV_SOURCE.to_string(), 1, no_diagnostics, "r.reward")
    }

    /// The semantic token type of the token starting at byte `at`.
    fn token_type(doc: &Document, at: usize) -> SemanticTokenType {
        let tokens = semantic_tokens(doc).data;
        let (mut line, mut col) = (0u32, 0u32);
        for t in tokens {
            line += t.delta_line;
            col = if t.delta_line == 0 {
                col + t.delta_start
            } else {
                t.delta_start
            };
            let offset = doc.offset(Position::new(line, col));
            if offset == at {
                return TOKEN_TYPES[t.token_type as usize].clone();
            }
        }
        panic!("no token at {at}");
    }

    #[test]
    fn both_words_of_a_prev_source_name_the_source() {
        let doc = doc();
        let prev = PREV_SOURCE.find("prev").unwrap();
        let observation = PREV_SOURCE.find("observation").unwrap();
        assert_eq!(token_type(&doc, prev), SemanticTokenType::NAMESPACE);
        assert_eq!(token_type(&doc, observation), SemanticTokenType::NAMESPACE);
        // `.x` after a name is still a property.
        let x = PREV_SOURCE.rfind(".x").unwrap() + 1;
        assert_eq!(token_type(&doc, x), SemanticTokenType::PROPERTY);
    }

    #[test]
    fn hover_on_prev_explains_it() {
        let doc = doc();
        let Some(Hover {
            contents: HoverContents::Markup(m),
            ..
        }) = hover(&doc, PREV_SOURCE.find("prev").unwrap() + 1)
        else {
            panic!("no hover on `prev`");
        };
        assert_eq!(m.value, PREV);
        let labels: Vec<String> = completions(&doc).into_iter().map(|c| c.label).collect();
        assert!(
            labels.iter().any(|l| l == "prev.observation["),
            "{labels:?}"
        );
    }

    #[test]
    fn state_words_hover_and_complete_and_next_names_the_state() {
        let text = "reward r\ninput d: scalar\nstate best: scalar init 0 next max(best, d)\nmachine m {\n    stage a\n    stage b\n    a -> b when d > 1\n}\nterm t = next.best\n";
        let doc = Document::new(text.to_string(), 1, no_diagnostics, "r.reward");
        let hover_text = |at: usize| match hover(&doc, at) {
            Some(Hover {
                contents: HoverContents::Markup(m),
                ..
            }) => m.value,
            _ => panic!("no hover at {at}"),
        };
        assert!(hover_text(text.find("machine").unwrap()).starts_with("`machine NAME {"));
        assert!(hover_text(text.find("when").unwrap()).contains("GUARD"));
        // `best` in `next.best` is the state, not a field.
        let used = text.rfind("best").unwrap();
        let declared = text.find("best").unwrap();
        let i = doc.ident_at(used).expect("a name");
        assert_eq!(doc.resolve(i).map(|d| d.name_span.start), Some(declared));
        assert!(hover_text(used).contains("state `best`"));
        let labels: Vec<String> = completions(&doc).into_iter().map(|c| c.label).collect();
        for word in [
            "state",
            "machine",
            "stage",
            "init",
            "next",
            "when",
            "pays",
            "episode.step",
            "prev.action[",
        ] {
            assert!(labels.iter().any(|l| l == word), "{word}: {labels:?}");
        }
    }
}
