fn main() -> std::process::ExitCode {
    reflex_stance::cli::main(std::env::args().collect())
}
