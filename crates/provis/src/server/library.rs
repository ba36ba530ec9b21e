//! The component library over HTTP: `GET /api/library` lists what `add-component` can
//! instantiate; `GET /docs/component/ID/` is a component's documentation page (its
//! Markdown rendered safely), `GET /docs/component/ID/FILE` a file of its folder (images,
//! PDFs, the model), confined like `/docs/` ([`super::docs::resolve`]).
//!
//! Safe rendering: the page is the manifest's Markdown with raw HTML shown as text (a
//! component from an upload or a shared folder must not run script in a user's viewer),
//! links and images only to relative URLs (the component's own files), `http(s):` and
//! `mailto:`; the response carries a Content-Security-Policy that allows no script at all.

use axum::extract::{Path as UrlPath, State};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use pulldown_cmark::{CowStr, Event, Options, Parser, Tag};
use serde::Serialize;

use super::docs::{content_type, resolve};
use super::AppState;
use crate::library::{Anchor, Component, Stock};
use crate::session::Protection;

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
    let listing = match app.library.as_deref() {
        Some(stock) => Listing {
            components: stock.library.components.iter().map(listed).collect(),
            invalid: stock.library.errors.len(),
        },
        None => Listing {
            components: Vec::new(),
            invalid: 0,
        },
    };
    match serde_json::to_vec(&listing) {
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
         <p class=\"facts\"><code>{id}</code> · {mass} kg · {power} W{light} · anchors: {anchors}</p>\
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
    let (Some(id), Some(stock)) = (id, app.library.clone()) else {
        return not_found();
    };
    let found = tokio::task::spawn_blocking(move || serve(&stock, &id, file.as_deref()))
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
