//! `rewardc fmt`: rewrite files in the canonical layout, or check them.

use super::{read, EXIT_ERRORS, EXIT_OK, EXIT_USAGE};
use crate::diagnostics::render_human;
use crate::SourceFile;
use std::path::PathBuf;

pub fn run(files: &[PathBuf], check: bool, diff: bool) -> i32 {
    let mut status = EXIT_OK;
    let mut unformatted = 0;
    for path in files {
        if path.as_os_str() == "-" {
            status = status.max(stdin_to_stdout());
            continue;
        }
        let Ok(bytes) = read(path) else {
            status = EXIT_USAGE;
            continue;
        };
        let name = path.display().to_string();
        let Ok(text) = String::from_utf8(bytes) else {
            eprintln!("error: `{name}` is not valid UTF-8");
            status = status.max(EXIT_ERRORS);
            continue;
        };
        let formatted = match rewardc_fmt::format(&text) {
            Ok(f) => f,
            Err(d) => {
                eprint!(
                    "{}",
                    render_human(&d, &SourceFile::new(name.as_str(), text))
                );
                eprintln!("error: cannot format `{name}`: it does not parse");
                status = status.max(EXIT_ERRORS);
                continue;
            }
        };
        if formatted == text {
            continue;
        }
        if diff {
            print!("{}", rewardc_fmt::unified_diff(&name, &text, &formatted));
        }
        if check || diff {
            unformatted += 1;
            if check {
                eprintln!("would reformat `{name}`");
            }
        } else if let Err(e) = std::fs::write(path, formatted) {
            eprintln!("error: cannot write `{name}`: {e}");
            status = EXIT_USAGE;
        }
    }
    if check && unformatted > 0 {
        eprintln!(
            "{unformatted} file{} would be reformatted (run `rewardc fmt` on {})",
            if unformatted == 1 { "" } else { "s" },
            if unformatted == 1 { "it" } else { "them" }
        );
    }
    if (check || diff) && unformatted > 0 {
        status = status.max(EXIT_ERRORS);
    }
    status
}

/// `rewardc fmt -`: formats standard input to standard output.
fn stdin_to_stdout() -> i32 {
    use std::io::Read;
    let mut text = String::new();
    if let Err(e) = std::io::stdin().read_to_string(&mut text) {
        eprintln!("error: cannot read standard input: {e}");
        return EXIT_USAGE;
    }
    match rewardc_fmt::format(&text) {
        Ok(f) => {
            print!("{f}");
            EXIT_OK
        }
        Err(d) => {
            eprint!("{}", render_human(&d, &SourceFile::new("<stdin>", text)));
            EXIT_ERRORS
        }
    }
}
