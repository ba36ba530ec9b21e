//! The component library over HTTP: `GET /api/library` lists what `add-component` can
//! instantiate; `POST /api/library` adds a user's component (designers; validated as the
//! bundled ones are, kept in `DATA/library/`, offered to every project at once);
//! `GET /docs/component/ID/` is a component's documentation page (its Markdown rendered
//! safely), `GET /docs/component/ID/FILE` a file of its folder (images, PDFs, the model),
//! confined like `/docs/` ([`super::docs::resolve`]).
//!
//! Safe rendering: the page is the manifest's Markdown with raw HTML shown as text (a
//! component from an upload or a shared folder must not run script in a user's viewer),
//! links and images only to relative URLs (the component's own files), `http(s):` and
//! `mailto:`; the response carries a Content-Security-Policy that allows no script at all.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock, RwLockReadGuard};

use axum::extract::{Path as UrlPath, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use base64::Engine as _;
use pulldown_cmark::{CowStr, Event, Options, Parser, Tag};
use serde::{Deserialize, Serialize};

use super::docs::{content_type, resolve};
use super::projects::Current;
use super::{AppState, ServerConfig};
use crate::library::{Anchor, Component, Stock};
use crate::session::{Protection, Right};

/// The server's library, shared by every project and the routes: what it was started
/// with, and the components users upload.
pub(crate) struct Shelf {
    stock: RwLock<Stock>,
    /// Where uploads are kept (`None`: refused).
    uploads: Option<PathBuf>,
}

impl Shelf {
    /// The library of `config` (`None` when it has none).
    pub fn new(config: &ServerConfig) -> Option<Arc<Shelf>> {
        config.library.clone().map(|stock| {
            Arc::new(Shelf {
                stock: RwLock::new(stock),
                uploads: config.library_uploads.clone(),
            })
        })
    }

    /// The components now.
    pub fn read(&self) -> RwLockReadGuard<'_, Stock> {
        self.stock.read().unwrap_or_else(|e| e.into_inner())
    }
}

/// One component as `/api/library` lists it (no server paths: files are URLs relative to
/// the project's base).
#[derive(Serialize)]
struct Listed<'a> {
    id: &'a str,
    name: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    url: Option<&'a str>,
    mass_kg: f64,
    power_w: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    flux_lm: Option<f64>,
    /// The photometry file's URL.
    #[serde(skip_serializing_if = "Option::is_none")]
    photometry: Option<String>,
    anchors: &'a [Anchor],
    lods: usize,
    /// The documentation page's URL.
    documentation: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    protection: Option<&'a Protection>,
}

/// `/api/library`'s body.
#[derive(Serialize)]
struct Listing<'a> {
    components: Vec<Listed<'a>>,
    /// How many components of the folder are invalid (left out; the server's log and
    /// `provis library list` say why).
    invalid: usize,
}

/// The URL of a file of component `id`'s folder, relative to the project's base.
fn file_url(c: &Component, path: &std::path::Path) -> String {
    let name = path
        .strip_prefix(c.model.parent().unwrap_or(std::path::Path::new("")))
        .unwrap_or(path);
    format!("docs/component/{}/{}", c.id, name.display())
}

fn listed(c: &Component) -> Listed<'_> {
    Listed {
        id: &c.id,
        name: &c.name,
        url: c.url.as_deref(),
        mass_kg: c.mass_kg,
        power_w: c.power_w,
        flux_lm: c.flux_lm,
        photometry: c.photometry.as_ref().map(|p| file_url(c, p)),
        anchors: &c.anchors,
        lods: c.lods,
        documentation: format!("docs/component/{}/", c.id),
        protection: c.protection.as_ref(),
    }
}

/// `GET /api/library` (an empty list on a server without a library).
pub(crate) async fn list(State(app): State<AppState>) -> Response {
    let body = {
        let stock = app.library.as_deref().map(Shelf::read);
        let listing = match stock.as_deref() {
            Some(stock) => Listing {
                components: stock.library.components.iter().map(listed).collect(),
                invalid: stock.library.errors.len(),
            },
            None => Listing {
                components: Vec::new(),
                invalid: 0,
            },
        };
        serde_json::to_vec(&listing)
    };
    match body {
        Ok(body) => (
            [
                (header::CONTENT_TYPE, "application/json"),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            body,
        )
            .into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

/// `GET /api/library/{id}/scene`: component `id`'s model triangulated as `/api/scene`
/// is (its own frame, metres, no lighting yet), for the viewer's thumbnails and its
/// placement preview; 404 for an id the library does not have.
pub(crate) async fn model(State(app): State<AppState>, UrlPath(id): UrlPath<String>) -> Response {
    let mesh = app.library.as_deref().and_then(|shelf| {
        let stock = shelf.read();
        stock
            .model(&id)
            .map(|m| super::mesh::scene_mesh(m, &Default::default()))
    });
    let Some(mesh) = mesh else {
        return not_found();
    };
    match serde_json::to_vec(&mesh) {
        Ok(body) => (
            [
                (header::CONTENT_TYPE, "application/json"),
                // A component's model never changes under its id (an upload takes a new id).
                (header::CACHE_CONTROL, "max-age=3600"),
            ],
            body,
        )
            .into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

/// Whether a link or image target may stay in a rendered page: a relative URL (no
/// scheme), `http:`, `https:` or `mailto:`. Anything else (`javascript:`, `data:`,
/// `file:`, …) is dropped.
pub fn safe_url(url: &str) -> bool {
    let url = url.trim();
    // A scheme is what comes before the first ':' if no '/', '?' or '#' comes first.
    match url.find([':', '/', '?', '#']) {
        Some(i) if url.as_bytes()[i] == b':' => {
            let scheme = url[..i].to_ascii_lowercase();
            matches!(scheme.as_str(), "http" | "https" | "mailto")
        }
        _ => !url.starts_with("//"),
    }
}

/// Renders Markdown (CommonMark with tables) to HTML with raw HTML escaped and unsafe
/// link and image targets replaced by `#`.
pub fn render_markdown(text: &str) -> String {
    let parser = Parser::new_ext(text, Options::ENABLE_TABLES).map(|event| match event {
        Event::Html(raw) | Event::InlineHtml(raw) => Event::Text(raw),
        Event::Start(Tag::Link {
            link_type,
            dest_url,
            title,
            id,
        }) if !safe_url(&dest_url) => Event::Start(Tag::Link {
            link_type,
            dest_url: CowStr::Borrowed("#"),
            title,
            id,
        }),
        Event::Start(Tag::Image {
            link_type,
            dest_url,
            title,
            id,
        }) if !safe_url(&dest_url) => Event::Start(Tag::Image {
            link_type,
            dest_url: CowStr::Borrowed("#"),
            title,
            id,
        }),
        other => other,
    });
    let mut out = String::with_capacity(text.len() * 3 / 2);
    pulldown_cmark::html::push_html(&mut out, parser);
    out
}

/// Escapes text for HTML.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A component's documentation page: its name, its figures, its Markdown.
fn page(c: &Component, markdown: &str) -> String {
    let light = match (&c.flux_lm, &c.photometry) {
        (_, Some(_)) => " · measured photometry".to_string(),
        (Some(f), None) => format!(" · {f} lm"),
        _ => String::new(),
    };
    let anchors: Vec<&str> = c.anchors.iter().map(|a| a.name.as_str()).collect();
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{name}</title><style>{STYLE}</style></head><body>\
         <p class=\"facts\"><code>{id}</code> · {mass} kg · {power} W{light} · anchors: {anchors} · \
         <a href=\"../../../#component={id}\" target=\"_top\">open in the viewer</a></p>\
         {body}</body></html>\n",
        name = escape(&c.name),
        id = escape(&c.id),
        mass = c.mass_kg,
        power = c.power_w,
        light = escape(&light),
        anchors = escape(&anchors.join(", ")),
        body = render_markdown(markdown),
    )
}

/// The page's own style (inline: the policy allows no other).
const STYLE: &str = "body{font:15px/1.45 system-ui,sans-serif;max-width:46em;margin:1em auto;\
padding:0 1em;color:#222}img{max-width:100%}table{border-collapse:collapse}\
td,th{border:1px solid #ccc;padding:.2em .5em}.facts{color:#555;font-size:90%}\
code{background:#f3f3f3;padding:0 .2em}";

/// No script, no plugin, no form; images from the server or the web; framed by the
/// viewer only.
const POLICY: &str = "default-src 'none'; img-src 'self' https: http:; style-src 'unsafe-inline'; \
frame-ancestors 'self'; base-uri 'none'; form-action 'none'";

fn not_found() -> Response {
    (StatusCode::NOT_FOUND, "no such document").into_response()
}

/// `GET /docs/component/{id}`: to the page, whose relative links need the final `/`.
pub(crate) async fn redirect(UrlPath(id): UrlPath<String>) -> Response {
    // Relative, so that `/p/NAME/…` keeps its prefix.
    let to = format!("{}/", id.rsplit('/').next().unwrap_or(&id));
    (StatusCode::PERMANENT_REDIRECT, [(header::LOCATION, to)]).into_response()
}

/// `GET /docs/component/{id}/` (the page) and `GET /docs/component/{id}/{*file}`.
pub(crate) async fn route(
    State(app): State<AppState>,
    UrlPath(parts): UrlPath<Vec<(String, String)>>,
) -> Response {
    let mut id = None;
    let mut file = None;
    for (key, value) in parts {
        match key.as_str() {
            "id" => id = Some(value),
            "file" => file = Some(value),
            _ => {}
        }
    }
    let (Some(id), Some(shelf)) = (id, app.library.clone()) else {
        return not_found();
    };
    let found = tokio::task::spawn_blocking(move || serve(&shelf.read(), &id, file.as_deref()))
        .await
        .ok()
        .flatten();
    found.unwrap_or_else(not_found)
}

/// The response for `file` of component `id` (`None`/empty: its page), or `None`.
fn serve(stock: &Stock, id: &str, file: Option<&str>) -> Option<Response> {
    let c = stock.get(id)?;
    let folder = stock.folder(id)?;
    match file.filter(|f| !f.is_empty()) {
        None => {
            let markdown = std::fs::read_to_string(&c.documentation).ok()?;
            Some(
                (
                    [
                        (header::CONTENT_TYPE, "text/html; charset=utf-8"),
                        (header::CONTENT_SECURITY_POLICY, POLICY),
                        (header::CACHE_CONTROL, "no-cache"),
                    ],
                    page(c, &markdown),
                )
                    .into_response(),
            )
        }
        Some(f) => {
            let path = resolve(folder, f)?;
            let body = std::fs::read(&path).ok()?;
            let kind = content_type(&path);
            // A file of the folder is never rendered as a page of the server's origin.
            let kind = if kind.starts_with("text/html") || kind == "image/svg+xml" {
                "text/plain; charset=utf-8"
            } else {
                kind
            };
            Some(
                (
                    [
                        (header::CONTENT_TYPE, kind),
                        (header::CONTENT_SECURITY_POLICY, POLICY),
                    ],
                    body,
                )
                    .into_response(),
            )
        }
    }
}

/// `POST /api/library`'s body: the component's id and its files by name (text as it is;
/// binary files as `base64:` followed by their Base64).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Upload {
    id: String,
    files: BTreeMap<String, String>,
}

/// The largest upload body, bytes (16 MiB: a model with its textures and a PDF).
pub const MAX_UPLOAD_BYTES: usize = 16 << 20;

/// The most files an upload may hold.
pub const MAX_UPLOAD_FILES: usize = 32;

/// A refused upload: its status and why (the component reader's `file:line:column` with
/// the file named as uploaded).
fn refused(status: StatusCode, file: Option<&str>, error: impl std::fmt::Display) -> Response {
    let body = serde_json::json!({ "error": error.to_string(), "file": file });
    (
        status,
        [(header::CONTENT_TYPE, "application/json")],
        body.to_string(),
    )
        .into_response()
}

/// `POST /api/library` (designers and admins of the project the request is for): writes
/// the files into a folder of their own beside `DATA/library/`, validates them as every
/// library component is (`library/README.md`: the manifest, the model read with the
/// limits of scene files and without a warning, the documentation), then moves the folder
/// to `DATA/library/ID/` and offers the component to every open project (projects opened
/// later read it at their start). 201 with the listing entry; 422 with the error when
/// the component is invalid; 409 when the id is taken; 403 without the right; 404 when
/// the server keeps no uploads (no `--data`). Nothing is kept of a refused upload.
pub(crate) async fn upload(
    State(app): State<AppState>,
    Current(live): Current,
    headers: HeaderMap,
    body: axum::body::Bytes,
) -> Response {
    let Some(shelf) = app.library.clone() else {
        return refused(StatusCode::NOT_FOUND, None, "this server has no library");
    };
    let Some(uploads) = shelf.uploads.clone() else {
        return refused(
            StatusCode::NOT_FOUND,
            None,
            "this server keeps no uploads (start it with --data)",
        );
    };
    let viewer = super::http::viewer(&app, &live, &headers);
    if !viewer.role.can(Right::Assemble) {
        return refused(
            StatusCode::FORBIDDEN,
            None,
            format!(
                "a {} may not add components to the library (designers and admins may)",
                viewer.role.as_str()
            ),
        );
    }
    let upload: Upload = match serde_json::from_slice(&body) {
        Ok(u) => u,
        Err(e) => return refused(StatusCode::BAD_REQUEST, None, format!("not an upload: {e}")),
    };
    let result = tokio::task::spawn_blocking(move || add_upload(&shelf, &uploads, upload)).await;
    let (id, listing) = match result {
        Ok(Ok(done)) => done,
        Ok(Err(response)) => return response,
        Err(e) => return refused(StatusCode::INTERNAL_SERVER_ERROR, None, e),
    };
    // Every open project offers it now.
    if let Some(shelf) = app.library.as_deref() {
        let stock = shelf.read();
        for live in app.projects.open_now() {
            stock.stock_one(&id, &mut super::hub::lock(&live.hub).session);
        }
    }
    eprintln!("library: component '{id}' added by upload");
    (
        StatusCode::CREATED,
        [(header::CONTENT_TYPE, "application/json")],
        listing,
    )
        .into_response()
}

/// Writes, validates and adds an upload; its id and its listing entry, or the refusal.
fn add_upload(shelf: &Shelf, uploads: &Path, upload: Upload) -> Result<(String, String), Response> {
    let bad = |file: Option<&str>, e: String| refused(StatusCode::UNPROCESSABLE_ENTITY, file, e);
    let id = upload.id;
    if !crate::library::is_id(&id) {
        return Err(bad(
            None,
            format!("id {id:?}: expected lower-case letters, digits and hyphens"),
        ));
    }
    if upload.files.len() > MAX_UPLOAD_FILES {
        return Err(bad(
            None,
            format!("{} files: at most {MAX_UPLOAD_FILES}", upload.files.len()),
        ));
    }
    for name in upload.files.keys() {
        let plain = !name.is_empty()
            && !name.starts_with('.')
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
        if !plain {
            return Err(bad(
                Some(name),
                format!("file name {name:?}: letters, digits, '-', '_' and '.' only, not first"),
            ));
        }
    }
    if shelf.read().get(&id).is_some() {
        return Err(refused(
            StatusCode::CONFLICT,
            None,
            format!("the library has a component '{id}' already"),
        ));
    }
    let nonce = {
        let mut b = [0u8; 8];
        getrandom::fill(&mut b).map_err(|e| refused(StatusCode::INTERNAL_SERVER_ERROR, None, e))?;
        b.iter().map(|x| format!("{x:02x}")).collect::<String>()
    };
    let staging = uploads.join(format!(".upload-{nonce}"));
    let folder = staging.join(&id);
    let cleanup = |r: Response| {
        let _ = std::fs::remove_dir_all(&staging);
        r
    };
    std::fs::create_dir_all(&folder)
        .map_err(|e| refused(StatusCode::INTERNAL_SERVER_ERROR, None, e))?;
    for (name, content) in &upload.files {
        let bytes = match content.strip_prefix("base64:") {
            Some(b64) => base64::engine::general_purpose::STANDARD
                .decode(b64.trim())
                .map_err(|e| cleanup(bad(Some(name), format!("not Base64: {e}"))))?,
            None => content.clone().into_bytes(),
        };
        std::fs::write(folder.join(name), bytes)
            .map_err(|e| cleanup(refused(StatusCode::INTERNAL_SERVER_ERROR, Some(name), e)))?;
    }
    // Validated in its staging folder; the error names the file as it was uploaded.
    let shown = |e: &crate::library::Error| {
        let name = e
            .file
            .strip_prefix(&folder)
            .map(|p| p.display().to_string())
            .unwrap_or_else(|_| id.clone());
        let at = e
            .location
            .map(|(l, c)| format!(":{l}:{c}"))
            .unwrap_or_default();
        (name.clone(), format!("{name}{at}: {}", e.message))
    };
    let mut stock = shelf.stock.write().unwrap_or_else(|e| e.into_inner());
    let mut trial = Stock::default();
    if let Err(e) = trial.add_folder(&folder) {
        let (file, message) = shown(&e);
        return Err(cleanup(bad(Some(&file), message)));
    }
    let dest = uploads.join(&id);
    if dest.exists() || stock.get(&id).is_some() {
        return Err(cleanup(refused(
            StatusCode::CONFLICT,
            None,
            format!("the library has a component '{id}' already"),
        )));
    }
    std::fs::rename(&folder, &dest)
        .map_err(|e| cleanup(refused(StatusCode::INTERNAL_SERVER_ERROR, None, e)))?;
    let _ = std::fs::remove_dir_all(&staging);
    // Read again where it stays (its paths are the kept folder's).
    match stock.add_folder(&dest) {
        Ok(c) => {
            let listing = serde_json::to_string(&listed(c))
                .map_err(|e| refused(StatusCode::INTERNAL_SERVER_ERROR, None, e))?;
            Ok((id, listing))
        }
        Err(e) => {
            let _ = std::fs::remove_dir_all(&dest);
            let (file, message) = shown(&e);
            Err(bad(Some(&file), message))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_html_and_script_urls_do_not_survive_rendering() {
        let html = render_markdown(
            "# Desk\n\n<script>alert(1)</script>\n\nSee <b onclick=x>this</b> \
             [a](javascript:alert(1)) [b](JAVASCRIPT:x) [c](manual.pdf) [d](https://example.com/x) \
             ![i](data:image/png;base64,AAAA) ![j](photo.png) [e](//evil.example/)\n\n\
             | a | b |\n|---|---|\n| 1 | 2 |\n",
        );
        assert!(html.contains("<h1>Desk</h1>"), "{html}");
        assert!(!html.contains("<script"), "{html}");
        assert!(html.contains("&lt;script&gt;"), "{html}");
        assert!(!html.contains("<b "), "{html}");
        assert!(!html.to_lowercase().contains("javascript:"), "{html}");
        assert!(!html.contains("data:image"), "{html}");
        assert!(!html.contains("//evil.example"), "{html}");
        assert!(html.contains("href=\"manual.pdf\""), "{html}");
        assert!(html.contains("href=\"https://example.com/x\""), "{html}");
        assert!(html.contains("src=\"photo.png\""), "{html}");
        assert!(html.contains("<table>"), "{html}");
    }

    #[test]
    fn only_relative_web_and_mail_urls_are_safe() {
        for ok in [
            "manual.pdf",
            "img/front.png",
            "#dimensions",
            "?x=1",
            "https://maker.example/desk",
            "HTTP://x",
            "mailto:sales@maker.example",
            "a/b:c",
        ] {
            assert!(safe_url(ok), "{ok}");
        }
        for bad in [
            "javascript:alert(1)",
            " javascript:x",
            "vbscript:x",
            "data:text/html,x",
            "file:///etc/passwd",
            "//evil.example/",
        ] {
            assert!(!safe_url(bad), "{bad}");
        }
    }
}
