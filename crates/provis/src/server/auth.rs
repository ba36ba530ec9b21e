//! Who is who (issue #23): a server on a stored project lets in only holders of a
//! credential of its store — an `api` token (`provis user add`; `Authorization: Bearer
//! TOKEN` on HTTP, or `token` in the WebSocket `hello`) or a browser session (the
//! `provis_session` cookie: `HttpOnly`, `SameSite=Strict`, set when an invitation link is
//! redeemed at `/invite/{token}`). The role on the project is the store's; a client may ask
//! for less, never more. `/api/*`, `/textures/*` and `/docs/*` answer 401 without a
//! credential; the WebSocket answers `hello` with an `unauthorized` error and closes.
//!
//! Accounts are the store's, for all its projects: a user's role on project `NAME` is their
//! grant there, else their role everywhere; an account of some projects only (an invitation
//! for one project) has no other open to it — those answer 404, as a project the server
//! does not have.
//!
//! A server in memory (no store) or started `--open` lets anyone in with the role asked for,
//! capped by `--max-role`, as before identity existed.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use axum::extract::{Path, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{Html, IntoResponse, Response};
use axum::Form;
use serde::Deserialize;

use super::projects::ProjectName;
use super::AppState;
use crate::session::Role;
use crate::store::{Store, StoreError, UserInfo, SESSION_DAYS};

/// The browser session's cookie.
pub const COOKIE: &str = "provis_session";

/// How long a checked credential is trusted before the store is asked again (a removed
/// user is out within this time).
const CACHE_TTL: Duration = Duration::from_secs(5);

/// An identified user on one project.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Identity {
    /// The account's name.
    pub name: String,
    /// Their role on the project.
    pub role: Role,
}

/// The server's admission policy.
pub(crate) enum Gate {
    /// Anyone, with the role asked for, capped.
    Open {
        /// The highest role granted.
        max_role: Role,
    },
    /// Holders of a credential of the store.
    Accounts(Box<Accounts>),
}

/// Credentials checked against the store (its own connection), with a short cache.
pub(crate) struct Accounts {
    store: Mutex<Store>,
    cache: Mutex<HashMap<String, (Option<UserInfo>, Instant)>>,
}

impl Accounts {
    /// Credentials of `store`.
    pub fn new(store: Store) -> Accounts {
        Accounts {
            store: Mutex::new(store),
            cache: Mutex::default(),
        }
    }

    fn store(&self) -> std::sync::MutexGuard<'_, Store> {
        self.store.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Who holds `token`, if anyone.
    pub fn user(&self, token: &str) -> Option<UserInfo> {
        // Tokens are 64 hex digits: anything else is no token (and costs no query).
        if token.len() != 64 || !token.bytes().all(|b| b.is_ascii_hexdigit()) {
            return None;
        }
        let key = crate::store::token_key(token);
        if let Some((who, at)) = self
            .cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
        {
            if at.elapsed() < CACHE_TTL {
                return who.clone();
            }
        }
        let who = match self.store().authenticate(token) {
            Ok(found) => found.map(|c| c.user),
            Err(e) => {
                eprintln!("provis serve: cannot check a credential: {e}");
                None
            }
        };
        let mut cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        if cache.len() > 10_000 {
            cache.clear(); // a flood of made-up tokens does not grow it without bound
        }
        cache.insert(key, (who.clone(), Instant::now()));
        who
    }

    /// Who holds `token` and their role on `project`, if it is open to them.
    pub fn identify(&self, token: &str, project: &str) -> Option<Identity> {
        let user = self.user(token)?;
        Some(Identity {
            role: user.role_on(project)?,
            name: user.name,
        })
    }
}

/// The credential a request carries: `Authorization: Bearer TOKEN`, else the session
/// cookie.
pub(crate) fn credential(headers: &HeaderMap) -> Option<String> {
    if let Some(v) = headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
    {
        if let Some(t) = v.strip_prefix("Bearer ") {
            return Some(t.trim().to_string());
        }
    }
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|c| c.trim().split_once('='))
        .find(|(k, _)| *k == COOKIE)
        .map(|(_, v)| v.to_string())
}

/// Who a request is from on `project`, under the gate (`None` under an open gate, or when
/// the project is not open to them).
pub(crate) fn identify(
    gate: &Gate,
    headers: &HeaderMap,
    project: Option<&str>,
) -> Option<Identity> {
    match gate {
        Gate::Open { .. } => None,
        Gate::Accounts(a) => {
            credential(headers).and_then(|t| project.and_then(|p| a.identify(&t, p)))
        }
    }
}

/// The answer to a request without a valid credential.
pub(crate) fn unauthorized() -> Response {
    (
        StatusCode::UNAUTHORIZED,
        [(header::WWW_AUTHENTICATE, "Bearer realm=\"provis\"")],
        "sign in: an invitation link, or Authorization: Bearer TOKEN (provis user add)",
    )
        .into_response()
}

/// Middleware of the data routes: under accounts, 401 without a valid credential, and 404
/// for a project not open to its holder (as for one the server does not have: the answer
/// tells nobody which projects exist).
pub(crate) async fn require(State(app): State<AppState>, request: Request, next: Next) -> Response {
    if let Gate::Accounts(a) = app.gate.as_ref() {
        let Some(user) = credential(request.headers()).and_then(|t| a.user(&t)) else {
            return unauthorized();
        };
        let asked = request.extensions().get::<ProjectName>();
        let project = app.projects.name_of(asked).unwrap_or_default();
        if user.role_on(project).is_none() {
            return super::projects::Unavailable::Unknown(project.to_string()).into_response();
        }
    }
    next.run(request).await
}

fn page(status: StatusCode, title: &str, body: &str) -> Response {
    let html = format!(
        "<!doctype html><html lang=\"en\"><meta charset=\"utf-8\"><title>Provis — {title}</title>\
         <meta name=\"viewport\" content=\"width=device-width\">\
         <style>body{{font:16px system-ui,sans-serif;max-width:28em;margin:4em auto;padding:0 1em}}\
         input,button{{font:inherit;padding:.4em}}</style><h1>{title}</h1>{body}</html>"
    );
    (status, [(header::CACHE_CONTROL, "no-store")], Html(html)).into_response()
}

/// The page of an unknown, used or expired invitation.
fn invalid_invitation() -> Response {
    page(
        StatusCode::GONE,
        "Invitation not valid",
        "<p>This invitation is unknown, used or expired: ask for another.</p>",
    )
}

/// The page of a server without accounts.
fn no_invitations() -> Response {
    page(
        StatusCode::NOT_FOUND,
        "No invitations",
        "<p>This server lets everyone in.</p>",
    )
}

/// The page of a store that failed.
fn failure(e: &StoreError) -> Response {
    page(
        StatusCode::INTERNAL_SERVER_ERROR,
        "Error",
        &escape(&e.to_string()),
    )
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn accounts(app: &AppState) -> Option<&Accounts> {
    match app.gate.as_ref() {
        Gate::Accounts(a) => Some(a.as_ref()),
        Gate::Open { .. } => None,
    }
}

/// `GET /invite/{token}`: the sign-in form of a valid invitation.
pub(crate) async fn invitation(State(app): State<AppState>, Path(token): Path<String>) -> Response {
    let Some(a) = accounts(&app) else {
        return no_invitations();
    };
    match a.store().invitation(&token) {
        Ok(Some((role, project))) => {
            let on = project.map_or("every project".to_string(), |p| {
                format!("project {}", escape(&p))
            });
            page(
                StatusCode::OK,
                "Join the session",
                &format!(
                    "<p>This invitation makes you a <b>{}</b> on {on}.</p>\
                     <form method=\"post\"><label>Your name <input name=\"name\" required maxlength=\"40\" autofocus></label> \
                     <button>Join</button></form>",
                    role.as_str()
                ),
            )
        }
        Ok(None) => invalid_invitation(),
        Err(e) => failure(&e),
    }
}

/// The sign-in form.
#[derive(Debug, Deserialize)]
pub(crate) struct SignIn {
    name: String,
}

/// `POST /invite/{token}`: redeems the invitation, sets the session cookie and goes to the
/// viewer.
pub(crate) async fn redeem(
    State(app): State<AppState>,
    Path(token): Path<String>,
    Form(form): Form<SignIn>,
) -> Response {
    let Some(a) = accounts(&app) else {
        return no_invitations();
    };
    let (project, redeemed) = {
        let mut store = a.store();
        let project = store.invitation(&token).ok().flatten().and_then(|(_, p)| p);
        (project, store.redeem(&token, &form.name))
    };
    // An invitation for another project than the default one goes to its page.
    let to = match project {
        Some(p) if app.projects.default_name() != Some(p.as_str()) => {
            super::projects::project_path(&p)
        }
        _ => "/".to_string(),
    };
    match redeemed {
        Ok((_, session)) => {
            let cookie = format!(
                "{COOKIE}={session}; HttpOnly; SameSite=Strict; Path=/; Max-Age={}",
                SESSION_DAYS * 86_400
            );
            let mut response = (StatusCode::SEE_OTHER, [(header::LOCATION, to)]).into_response();
            if let Ok(v) = HeaderValue::from_str(&cookie) {
                response.headers_mut().insert(header::SET_COOKIE, v);
            }
            response
        }
        Err(e @ (StoreError::UserExists(_) | StoreError::BadName(_))) => page(
            StatusCode::BAD_REQUEST,
            "Choose another name",
            &format!(
                "<p>{}</p><p><a href=\"\">Back</a></p>",
                escape(&e.to_string())
            ),
        ),
        Err(StoreError::BadInvitation) => invalid_invitation(),
        Err(e) => failure(&e),
    }
}

/// `POST /signout`: ends the browser's session and clears its cookie.
pub(crate) async fn sign_out(State(app): State<AppState>, headers: HeaderMap) -> Response {
    if let (Some(a), Some(token)) = (accounts(&app), credential(&headers)) {
        let _ = a.store().end_session(&token);
        a.cache.lock().unwrap_or_else(|e| e.into_inner()).clear();
    }
    let mut response = (StatusCode::SEE_OTHER, [(header::LOCATION, "/")]).into_response();
    let clear = format!("{COOKIE}=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0");
    if let Ok(v) = HeaderValue::from_str(&clear) {
        response.headers_mut().insert(header::SET_COOKIE, v);
    }
    response
}
