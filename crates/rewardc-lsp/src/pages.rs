//! The links of diagnostic codes to their explanation pages.
//!
//! The pages are compiled into the binary (`rewardc explain CODE` prints
//! them), and the project publishes them at no URL, so the server writes
//! the page of a code it reports to the user's cache directory, once per
//! session, and links that file. The pages of one version share a folder
//! (`rewardc/VERSION/errors/CODE.md`); a file whose text differs from the
//! compiled page is replaced. Where no cache directory is known or it
//! cannot be written, the diagnostic goes without a link (its code is
//! still shown, for `rewardc explain`).

use lsp_types::Uri;
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The explanation pages this server has linked, by code.
pub struct Pages {
    /// `CACHE/rewardc/VERSION/errors`, where the pages are written.
    dir: Option<PathBuf>,
    links: RefCell<HashMap<String, Option<Uri>>>,
}

impl Pages {
    /// Pages written under `cache` (the user's cache directory).
    pub fn new(cache: Option<PathBuf>) -> Pages {
        Pages {
            dir: cache.map(|c| {
                c.join("rewardc")
                    .join(env!("CARGO_PKG_VERSION"))
                    .join("errors")
            }),
            links: RefCell::new(HashMap::new()),
        }
    }

    /// Pages written under the user's cache directory: `$XDG_CACHE_HOME`
    /// when it is an absolute path, else the platform's (`~/.cache`,
    /// `~/Library/Caches`, `%LOCALAPPDATA%`).
    pub fn in_user_cache() -> Pages {
        Pages::new(user_cache_dir())
    }

    /// A link to the page of `code`, written first if this session has not
    /// written it; `None` when `code` has no page or it cannot be written.
    pub fn link(&self, code: &str) -> Option<Uri> {
        if let Some(link) = self.links.borrow().get(code) {
            return link.clone();
        }
        let link = self.write(code);
        self.links
            .borrow_mut()
            .insert(code.to_string(), link.clone());
        link
    }

    fn write(&self, code: &str) -> Option<Uri> {
        let info = rewardc_diagnostics::lookup(code)?.info();
        let (code, page) = (info.code, info.explanation);
        let dir = self.dir.as_ref()?;
        let path = dir.join(format!("{code}.md"));
        if std::fs::read_to_string(&path).ok().as_deref() != Some(page) {
            std::fs::create_dir_all(dir).ok()?;
            // Through a file of this process's own, so that a reader (or
            // another server) never sees half a page.
            let partial = dir.join(format!("{code}.md.{}.partial", std::process::id()));
            std::fs::write(&partial, page).ok()?;
            if std::fs::rename(&partial, &path).is_err() {
                let _ = std::fs::remove_file(&partial);
                return None;
            }
        }
        file_uri(&path)
    }
}

fn user_cache_dir() -> Option<PathBuf> {
    let absolute = |v: std::ffi::OsString| Some(PathBuf::from(v)).filter(|p| p.is_absolute());
    if let Some(dir) = std::env::var_os("XDG_CACHE_HOME").and_then(absolute) {
        return Some(dir);
    }
    if cfg!(windows) {
        return std::env::var_os("LOCALAPPDATA").and_then(absolute);
    }
    let home = std::env::var_os("HOME").and_then(absolute)?;
    Some(if cfg!(target_os = "macos") {
        home.join("Library/Caches")
    } else {
        home.join(".cache")
    })
}

/// The `file:` URI of the absolute path `path`, its bytes percent-encoded
/// where a URI path may not hold them.
pub fn file_uri(path: &Path) -> Option<Uri> {
    let text = path.to_str()?;
    let mut slashed = text.replace('\\', "/");
    if !slashed.starts_with('/') {
        // A Windows path, `C:/...`.
        slashed.insert(0, '/');
    }
    let mut uri = String::from("file://");
    for b in slashed.bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~:".contains(&b) {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("rewardc pages {}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_page_is_written_once_and_linked() {
        let cache = temp("written");
        let pages = Pages::new(Some(cache.clone()));
        let link = pages.link("E0003").expect("a link");
        let path = cache.join(format!(
            "rewardc/{}/errors/E0003.md",
            env!("CARGO_PKG_VERSION")
        ));
        assert_eq!(link, file_uri(&path).unwrap());
        assert!(
            link.as_str().contains("rewardc%20pages"),
            "{}",
            link.as_str()
        );
        let page = rewardc_diagnostics::lookup("E0003")
            .unwrap()
            .info()
            .explanation;
        assert_eq!(std::fs::read_to_string(&path).unwrap(), page);
        // A stale page (another build of the version) is replaced.
        std::fs::write(&path, "stale").unwrap();
        assert_eq!(Pages::new(Some(cache.clone())).link("E0003"), Some(link));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), page);
        std::fs::remove_dir_all(&cache).unwrap();
    }

    #[test]
    fn no_link_without_a_page_or_a_writable_cache() {
        assert_eq!(Pages::new(None).link("E0003"), None);
        let cache = temp("unknown");
        assert_eq!(Pages::new(Some(cache.clone())).link("E9999"), None);
        // A cache "directory" that is a file cannot hold pages.
        std::fs::write(&cache, "a file").unwrap();
        assert_eq!(Pages::new(Some(cache.clone())).link("E0003"), None);
        std::fs::remove_file(&cache).unwrap();
    }

    #[test]
    fn file_uris_are_percent_encoded() {
        let uri = file_uri(Path::new("/tmp/a b/ü#1.md")).unwrap();
        assert_eq!(uri.as_str(), "file:///tmp/a%20b/%C3%BC%231.md");
    }
}
