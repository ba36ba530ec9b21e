//! `GET /docs/{path}`: the objects' documentation from `DATA/docs/`, confined to that
//! folder — no `..`, no absolute paths, no symbolic link anywhere on the way (a link
//! there could serve any file the server can read), regular files only.

use std::path::{Component, Path, PathBuf};

use axum::extract::{Path as UrlPath, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};

use super::AppState;

/// The file under `root` that `request` names, if it stays inside `root` through real
/// folders and names a regular file (module docs); `None` otherwise.
pub fn resolve(root: &Path, request: &str) -> Option<PathBuf> {
    let mut path = root.to_path_buf();
    if std::fs::symlink_metadata(root)
        .ok()?
        .file_type()
        .is_symlink()
    {
        return None;
    }
    let relative = Path::new(request);
    let mut any = false;
    for c in relative.components() {
        match c {
            Component::Normal(name) => {
                path.push(name);
                let meta = std::fs::symlink_metadata(&path).ok()?;
                if meta.file_type().is_symlink() {
                    return None;
                }
                any = true;
            }
            Component::CurDir => {}
            Component::ParentDir | Component::RootDir | Component::Prefix(_) => return None,
        }
    }
    let meta = std::fs::symlink_metadata(&path).ok()?;
    (any && meta.file_type().is_file()).then_some(path)
}

/// The content type of a documentation file, by its extension.
pub(crate) fn content_type(path: &Path) -> &'static str {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("html" | "htm") => "text/html; charset=utf-8",
        Some("md") => "text/markdown; charset=utf-8",
        Some("txt") => "text/plain; charset=utf-8",
        Some("css") => "text/css",
        Some("json") => "application/json",
        Some("png") => "image/png",
        Some("jpg" | "jpeg") => "image/jpeg",
        Some("svg") => "image/svg+xml",
        Some("pdf") => "application/pdf",
        _ => "application/octet-stream",
    }
}

/// `GET /docs/{path}` (404 without `--data`, or for anything [`resolve`] refuses).
pub(crate) async fn route(
    State(app): State<AppState>,
    UrlPath(request): UrlPath<String>,
) -> Response {
    let not_found = || (StatusCode::NOT_FOUND, "no such document").into_response();
    let Some(root) = app.docs_dir.as_deref() else {
        return not_found();
    };
    let root = root.to_path_buf();
    let found = tokio::task::spawn_blocking(move || {
        let path = resolve(&root, &request)?;
        let body = std::fs::read(&path).ok()?;
        Some((content_type(&path), body))
    })
    .await
    .ok()
    .flatten();
    match found {
        Some((kind, body)) => ([(header::CONTENT_TYPE, kind)], body).into_response(),
        None => not_found(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documents_stay_inside_their_folder() {
        let dir = std::env::temp_dir().join(format!("provis-docs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let docs = dir.join("docs");
        std::fs::create_dir_all(docs.join("desk")).unwrap();
        std::fs::write(docs.join("desk/manual.md"), "# Desk").unwrap();
        std::fs::write(dir.join("secret.txt"), "no").unwrap();
        std::os::unix::fs::symlink("/etc/passwd", docs.join("passwd")).unwrap();
        std::os::unix::fs::symlink(&dir, docs.join("up")).unwrap();
        std::os::unix::fs::symlink(docs.join("desk"), docs.join("linked")).unwrap();

        assert_eq!(
            resolve(&docs, "desk/manual.md"),
            Some(docs.join("desk/manual.md"))
        );
        assert_eq!(
            resolve(&docs, "./desk/manual.md"),
            Some(docs.join("desk/manual.md"))
        );
        for refused in [
            "passwd",
            "up/secret.txt",
            "linked/manual.md",
            "../secret.txt",
            "desk/../../secret.txt",
            "/etc/passwd",
            "desk",
            "",
            "missing.md",
        ] {
            assert_eq!(resolve(&docs, refused), None, "{refused}");
        }
        assert_eq!(content_type(Path::new("a/b.PDF")), "application/pdf");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
