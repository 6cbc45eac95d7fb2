//! Where a stage collects its diagnostics, and the proof that an error was
//! reported.

use crate::{Diagnostic, Severity};

/// Proof that an error has been reported. Only [`Sink::emit_error`] makes
/// one (the field is private), so a stage whose "no value" result carries it
/// cannot lose a declaration without telling the user why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ErrorGuaranteed(());

/// The diagnostics a stage has emitted, in order.
#[derive(Debug, Default)]
pub struct Sink {
    diagnostics: Vec<Diagnostic>,
    errors: usize,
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
    pub fn finish(self) -> Result<(), Vec<Diagnostic>> {
        if self.errors == 0 {
            Ok(())
        } else {
            Err(self.diagnostics)
        }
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
}
