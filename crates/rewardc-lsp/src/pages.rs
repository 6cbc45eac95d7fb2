//! The links of diagnostic codes to their pages on the documentation site.
//!
//! Each code has a page at `rewardc_diagnostics::DOCS_URL` (the site that
//! `make docs` builds from `docs/` and the explanation pages compiled into
//! the binary, which `rewardc explain CODE` prints); the server links it
//! from the diagnostic's code (`codeDescription.href`).

use lsp_types::Uri;

/// The pages the diagnostics' codes link to.
pub struct Pages;

impl Pages {
    /// The pages of the documentation site.
    pub fn on_site() -> Pages {
        Pages
    }

    /// A link to the page of `code`; `None` when `code` has no page.
    pub fn link(&self, code: &str) -> Option<Uri> {
        rewardc_diagnostics::lookup(code)?.info().url().parse().ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_links_its_page_on_the_site() {
        for info in rewardc_diagnostics::CODES {
            let link = Pages::on_site().link(info.code).expect("a link");
            assert_eq!(
                link.as_str(),
                format!("{}codes/{}.html", rewardc_diagnostics::DOCS_URL, info.code)
            );
        }
        assert_eq!(Pages::on_site().link("E9999"), None);
    }
}
