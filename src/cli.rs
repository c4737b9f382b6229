//! What the two command-line programs (`cog`, `run-experiment`) share.

/// Exit quietly, status 0, when standard output is a pipe whose reader has gone (`… | head`),
/// as ripgrep does, instead of the panic `println!` raises there ("failed printing to stdout:
/// Broken pipe"). Every other panic is reported as before.
pub fn quiet_broken_pipe() {
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload.downcast_ref::<String>().map(String::as_str).or_else(|| payload.downcast_ref::<&str>().copied()).unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        report(info)
    }));
}
