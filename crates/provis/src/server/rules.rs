//! `/api/rules`: the Expert's rules of a project (docs/expert.md). A project checks with
//! its own rules when it has them (set here, or by `provis import --rules`), else with the
//! server's (`provis serve --rules`). A new version is validated against the scene, kept
//! in the store (every version, with its author) before it is in force, and sent to the
//! project's Expert on the bus, which checks the current revision with it at once.
//!
//! ```text
//!  PUT /api/rules ──parse, validate──▶ store.set_rules ──▶ Hub::set_rules ──BusOrder──▶ Expert
//! ```

use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::hub::lock;
use super::projects::Current;
use super::AppState;
use crate::session::Right;

/// The rules a project's Expert checks with, and where they come from.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct RulesInForce {
    /// The rules.
    pub rules: expert::Rules,
    /// Their TOML text (empty: every rule's defaults).
    pub text: String,
    /// The project's own version, or `None` for the server's rules.
    pub version: Option<Version>,
}

/// A version of a project's own rules.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(crate) struct Version {
    /// 1, 2, … per project (0 on a server in memory, which keeps none).
    pub version: u64,
    /// When it was set, Unix ms.
    pub at_ms: u64,
    /// Who set it.
    pub author: String,
}

/// The body of `GET /api/rules` and of a successful `PUT` or `DELETE`.
#[derive(Serialize)]
struct Body<'a> {
    /// `"project"` (its own rules) or `"server"` (`provis serve --rules`, or the defaults).
    source: &'static str,
    /// The rules file's text.
    toml: &'a str,
    #[serde(flatten)]
    version: Option<&'a Version>,
}

fn answer(status: StatusCode, rules: &RulesInForce) -> Response {
    let body = Body {
        source: if rules.version.is_some() {
            "project"
        } else {
            "server"
        },
        toml: &rules.text,
        version: rules.version.as_ref(),
    };
    match serde_json::to_vec(&body) {
        Ok(body) => (
            status,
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

/// A refusal: `{"error": "rules.toml:3:1: …", "line"?, "column"?}`.
fn refused(status: StatusCode, error: String, location: Option<(usize, usize)>) -> Response {
    let mut body = serde_json::json!({ "error": error });
    if let Some((line, column)) = location {
        body["line"] = line.into();
        body["column"] = column.into();
    }
    (
        status,
        [(header::CONTENT_TYPE, "application/json")],
        body.to_string(),
    )
        .into_response()
}

/// `GET /api/rules`: the rules in force (anyone who may see the project).
pub(crate) async fn get(Current(live): Current) -> Response {
    let rules = lock(&live.hub).rules.clone();
    answer(StatusCode::OK, &rules)
}

/// `PUT /api/rules` (body: the rules file's text; designers and admins): 200 with the new
/// rules in force; 422 when they do not parse or name objects the scene lacks; 403
/// without the right; 503 when the store cannot keep them (nothing changes).
pub(crate) async fn put(
    State(app): State<AppState>,
    Current(live): Current,
    headers: HeaderMap,
    body: axum::body::Bytes,
) -> Response {
    set(&app, &live, &headers, Some(body)).await
}

/// `DELETE /api/rules` (designers and admins): back to the server's rules.
pub(crate) async fn delete(
    State(app): State<AppState>,
    Current(live): Current,
    headers: HeaderMap,
) -> Response {
    set(&app, &live, &headers, None).await
}

async fn set(
    app: &AppState,
    live: &super::projects::Live,
    headers: &HeaderMap,
    body: Option<axum::body::Bytes>,
) -> Response {
    let who = super::http::viewer(app, live, headers);
    if !who.role.can(Right::SetRules) {
        return refused(
            StatusCode::FORBIDDEN,
            format!(
                "a {} may not set the project's rules (designers and admins may)",
                who.role.as_str()
            ),
            None,
        );
    }
    let author = who.name.unwrap_or_else(|| "(open server)".into());
    let text = match body.as_deref().map(std::str::from_utf8) {
        Some(Ok(text)) => Some(text.to_string()),
        Some(Err(_)) => {
            return refused(
                StatusCode::UNPROCESSABLE_ENTITY,
                "rules.toml: not UTF-8 text".into(),
                None,
            )
        }
        None => None,
    };
    let parsed = match &text {
        Some(text) => match expert::Rules::from_toml(text) {
            Ok(rules) => Some(rules),
            Err(e) => {
                let at = e
                    .location
                    .map(|(l, c)| format!("{l}:{c}:"))
                    .unwrap_or_default();
                return refused(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    format!("rules.toml:{at} {}", e.message),
                    e.location,
                );
            }
        },
        None => None,
    };
    let hub_arc = live.hub.clone();
    let done = tokio::task::spawn_blocking(move || {
        let mut hub = lock(&hub_arc);
        let mut next = match (parsed, text) {
            (Some(rules), Some(text)) => {
                if let Err(e) = rules.validate_against(hub.session.scene()) {
                    return Err(refused(
                        StatusCode::UNPROCESSABLE_ENTITY,
                        format!("rules.toml: {}", e.message),
                        None,
                    ));
                }
                RulesInForce {
                    rules,
                    text,
                    version: Some(Version {
                        version: 0,
                        at_ms: crate::store::unix_ms() as u64,
                        author: author.clone(),
                    }),
                }
            }
            _ => hub.server_rules.clone(),
        };
        // Kept before it is in force: a rules change is never lost to a restart.
        if let Some(d) = hub.durable.as_mut() {
            let at = next.version.as_ref().map_or(0, |v| v.at_ms);
            let toml = next.version.is_some().then_some(next.text.as_str());
            match d
                .store
                .set_rules(d.project, at, &author, toml)
                .map_err(|e| e.to_string())
            {
                Ok(version) => {
                    if let Some(v) = next.version.as_mut() {
                        v.version = version;
                    }
                }
                Err(e) => {
                    return Err(refused(
                        StatusCode::SERVICE_UNAVAILABLE,
                        format!("the store cannot keep the rules: {e}"),
                        None,
                    ))
                }
            }
        }
        hub.set_rules(next.clone());
        Ok(next)
    })
    .await;
    match done {
        Ok(Ok(rules)) => {
            let project = live.name.as_deref().unwrap_or("(in memory)");
            match &rules.version {
                Some(v) => eprintln!(
                    "project {project}: rules version {} set by {}",
                    v.version, v.author
                ),
                None => eprintln!("project {project}: back to the server's rules"),
            }
            answer(StatusCode::OK, &rules)
        }
        Ok(Err(response)) => response,
        Err(e) => refused(StatusCode::INTERNAL_SERVER_ERROR, e.to_string(), None),
    }
}
