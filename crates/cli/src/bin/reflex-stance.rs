fn main() -> std::process::ExitCode {
    // A reader that stops early (`reflex-stance simulate | head -1`) closes the pipe: end
    // quietly by SIGPIPE like other command-line tools, instead of Rust's default of
    // ignoring the signal, which made every println! after it panic ("failed printing to
    // stdout: Broken pipe") with a backtrace.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    reflex_cli::main(std::env::args().collect())
}
