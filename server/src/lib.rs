//! The ictrl server and command line as a library: the `ictrl` binary (`main.rs`) parses its arguments and
//! calls [`commands::run`]; tests build the router ([`api::app`]) in-process from the same code.

pub mod api;
pub mod cli;
pub mod commands;
pub mod jobs;
pub mod policies;
pub mod recording;
pub mod references;
pub mod rollouts;
pub mod views;

/// The message of a caught panic (the text given to `panic!`, or empty).
pub(crate) fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}
