//! Shows what a fuzz input generates, for triage:
//! `cargo run -p rewardc-fuzzgen --example show -- source FILE` prints the
//! source `check_generated` builds from FILE (raw bytes, or hex with `--hex`).

use rewardc_fuzzgen::{source, Unstructured};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [what, file, rest @ ..] = args.as_slice() else {
        eprintln!("usage: show source FILE [--hex]");
        std::process::exit(2);
    };
    let mut data = std::fs::read(file).expect("read the input");
    if rest.iter().any(|a| a == "--hex") {
        let text = String::from_utf8(data).expect("hex text");
        let text = text.trim();
        data = (0..text.len() / 2)
            .map(|i| u8::from_str_radix(&text[2 * i..2 * i + 2], 16).expect("hex digits"))
            .collect();
    }
    match what.as_str() {
        "source" => {
            let mut u = Unstructured::new(&data);
            let mutate = u.ratio(1, 2).unwrap_or(false);
            let g = source::program(&mut u, mutate).expect("a program");
            println!("well-formed: {}\n{}", g.well_formed, g.text);
        }
        _ => {
            eprintln!("unknown: {what}");
            std::process::exit(2);
        }
    }
}
