//! Writing the command line's results to stdout: a closed pipe (`pcdp run --json | head -c 1`)
//! is an error the caller can see, and [`is_broken_pipe`] lets `main` end quietly on it, as
//! Unix tools do, instead of the panic of `println!`.

use std::io::Write;

/// Exit status after stdout was closed: 128 + SIGPIPE, what a shell reports for a tool the
/// closed pipe stopped.
pub const EXIT_BROKEN_PIPE: u8 = 141;

/// Writes `args` to stdout (through the `out!`/`outln!` macros).
pub fn write_out(args: std::fmt::Arguments<'_>) -> std::io::Result<()> {
    std::io::stdout().lock().write_fmt(args)
}

/// Whether an error (or one of its causes) is a write into a closed pipe.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// `print!` that returns the write's `io::Result` instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::output::write_out(format_args!($($arg)*))
    };
}

/// `println!` that returns the write's `io::Result` instead of panicking.
macro_rules! outln {
    () => {
        $crate::output::write_out(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::write_out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {out, outln};
