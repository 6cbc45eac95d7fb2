//! Where a stage collects its diagnostics, and the proof that an error was
//! reported.

use crate::{Diagnostic, Severity};

/// Proof that an error has been reported. Only [`Sink::emit_error`] makes
/// one (the field is private), so a stage whose "no value" result carries it
/// cannot lose a declaration without telling the user why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ErrorGuaranteed(());

/// The diagnostics a stage has emitted, in order.
///
/// A sink must end in [`Sink::finish`]: dropping one that holds errors
/// would lose them, so debug builds panic when that happens (the proofs it
/// handed out would then vouch for errors nobody sees).
#[derive(Debug, Default)]
#[must_use = "a sink's diagnostics are lost unless `finish()` hands them on"]
pub struct Sink {
    diagnostics: Vec<Diagnostic>,
    errors: usize,
    finished: bool,
}

impl Sink {
    pub fn new() -> Self {
        Sink::default()
    }

    /// Records `d` as an error and returns the proof that it was reported.
    /// A diagnostic whose code is registered as a warning is still recorded
    /// as an error here: the proof must not lie.
    pub fn emit_error(&mut self, d: Diagnostic) -> ErrorGuaranteed {
        self.diagnostics.push(d.with_severity(Severity::Error));
        self.errors += 1;
        ErrorGuaranteed(())
    }

    /// How many errors have been emitted.
    pub fn error_count(&self) -> usize {
        self.errors
    }

    /// Every diagnostic, in the order emitted.
    pub fn diagnostics(&self) -> &[Diagnostic] {
        &self.diagnostics
    }

    /// `Err` with every diagnostic when an error was emitted.
    pub fn finish(mut self) -> Result<(), Vec<Diagnostic>> {
        self.finished = true;
        if self.errors == 0 {
            Ok(())
        } else {
            Err(std::mem::take(&mut self.diagnostics))
        }
    }
}

impl Drop for Sink {
    fn drop(&mut self) {
        // Not while unwinding: a second panic would abort and hide the first.
        debug_assert!(
            self.finished || self.errors == 0 || std::thread::panicking(),
            "a sink holding {} error(s) was dropped without `finish()`: {:?}",
            self.errors,
            self.diagnostics.first().map(|d| &d.message),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Code;

    #[test]
    fn every_proof_comes_with_a_reported_error() {
        let mut sink = Sink::new();
        assert_eq!(sink.error_count(), 0);
        assert!(Sink::new().finish().is_ok());
        let d = Diagnostic::new(Code::UnusedLet, "unused").with_severity(Severity::Warning);
        let _proof: ErrorGuaranteed = sink.emit_error(d);
        assert_eq!(sink.error_count(), 1);
        assert_eq!(sink.diagnostics()[0].severity, Severity::Error);
        let ds = sink.finish().unwrap_err();
        assert_eq!(ds.len(), 1);
    }

    #[test]
    fn a_sink_without_errors_may_be_dropped() {
        let mut sink = Sink::new();
        sink.diagnostics
            .push(Diagnostic::new(Code::UnusedLet, "unused").with_severity(Severity::Warning));
        assert_eq!(sink.error_count(), 0);
        drop(sink);
    }

    #[test]
    #[cfg(debug_assertions)]
    fn a_sink_dropped_with_errors_unfinished_panics_in_debug_builds() {
        let dropped = std::panic::catch_unwind(|| {
            let mut sink = Sink::new();
            let _ = sink.emit_error(Diagnostic::new(Code::UnknownName, "x"));
        });
        let message = *dropped
            .expect_err("the drop must panic")
            .downcast::<String>()
            .unwrap();
        assert!(message.contains("dropped without `finish()`"), "{message}");
    }
}
