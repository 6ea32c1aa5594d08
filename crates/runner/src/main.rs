//! `flexarm`: the flexible-arm testbed's command-line tool. See `flexarm --help`.

fn main() -> std::process::ExitCode {
    flexarm::cli::main()
}
