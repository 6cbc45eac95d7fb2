//! The `rewardc` command line.

fn main() {
    std::process::exit(rewardc::cli::run());
}
