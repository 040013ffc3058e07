//! Subcommands of the `scanbench` binary, one module each, so `main.rs` stays a dispatcher.
