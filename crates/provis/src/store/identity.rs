//! Identity (issue #23): users, their roles per project, credentials and invitations.
//!
//! A credential is a 256-bit token from the operating system's random source, written as
//! 64 hexadecimal digits; the store keeps only its SHA-256 (a token has enough entropy that
//! a slow hash adds nothing), so a copy of the store lets nobody in. `provis user add`
//! makes an `api` token (for scripts and the WebSocket `hello`), an invitation link makes a
//! `session` token (the browser's cookie, valid [`SESSION_DAYS`] days).

use rusqlite::{params, OptionalExtension};
use serde::Serialize;
use sha2::{Digest, Sha256};

use super::{unix_ms, Store, StoreError};
use crate::session::Role;

/// How long a browser's session lasts, in days.
pub const SESSION_DAYS: i64 = 30;

/// A user, as listed.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct UserInfo {
    /// Row id.
    pub id: i64,
    /// The name (unique; the avatar's name).
    pub name: String,
    /// The role on projects without a grant; `None` (`none` in the store) for an account
    /// of some projects only, which opens no other.
    pub role: Option<Role>,
    /// Roles granted per project (name, role).
    pub grants: Vec<(String, Role)>,
    /// When the account was made (Unix ms).
    pub created_ms: i64,
}

impl UserInfo {
    /// The user's role on a project: its grant there, else their role; `None`: the
    /// project is closed to them.
    pub fn role_on(&self, project: &str) -> Option<Role> {
        self.grants
            .iter()
            .find(|(p, _)| p == project)
            .map_or(self.role, |(_, r)| Some(*r))
    }
}

/// Who a token belongs to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Credential {
    /// The user.
    pub user: UserInfo,
    /// `api` or `session`.
    pub kind: String,
    /// When it lapses (Unix ms), if ever.
    pub expires_ms: Option<i64>,
}

/// An invitation, once made: the token to put in its link (shown once).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Invitation {
    /// The one-time token.
    pub token: String,
    /// The role it grants.
    pub role: Role,
    /// The project it is for (all when `None`).
    pub project: Option<String>,
    /// When it lapses (Unix ms).
    pub expires_ms: i64,
}

/// A new 256-bit token, as 64 hexadecimal digits.
pub(crate) fn new_token() -> Result<String, StoreError> {
    let mut bytes = [0u8; 32];
    getrandom::fill(&mut bytes).map_err(|e| StoreError::Corrupt {
        path: Default::default(),
        what: format!("the system's random source failed: {e}"),
    })?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// A fresh identifier of a server run (16 hex digits).
pub fn new_epoch() -> String {
    new_token().map_or_else(|_| format!("{:016x}", unix_ms()), |t| t[..16].to_string())
}

/// The stored form of a token: its SHA-256, hexadecimal.
pub(crate) fn token_hash(token: &str) -> String {
    let digest = Sha256::digest(token.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The key a server may cache a checked token under (its hash: the token itself is not
/// kept in memory longer than the request).
pub fn token_key(token: &str) -> String {
    token_hash(token)
}

/// A user name: trimmed, 1 to 40 characters, no control characters.
fn check_name(name: &str) -> Result<String, StoreError> {
    let n = name.trim();
    if n.is_empty() || n.chars().count() > 40 || n.chars().any(char::is_control) {
        return Err(StoreError::BadName(name.to_string()));
    }
    Ok(n.to_string())
}

/// The text of a user's base role in the store.
fn base_role_text(role: Option<Role>) -> &'static str {
    role.map_or("none", Role::as_str)
}

/// A user's base role read from the store (`none`: no role without a grant).
fn base_role_of(text: &str) -> rusqlite::Result<Option<Role>> {
    if text == "none" {
        Ok(None)
    } else {
        role_of(text).map(Some)
    }
}

fn role_of(text: &str) -> rusqlite::Result<Role> {
    Role::parse(text).ok_or_else(|| {
        rusqlite::Error::FromSqlConversionFailure(
            0,
            rusqlite::types::Type::Text,
            format!("unknown role '{text}'").into(),
        )
    })
}

impl Store {
    /// Adds a user with a role on every project; returns their `api` token (shown once:
    /// only its hash is kept).
    pub fn add_user(&mut self, name: &str, role: Role) -> Result<(UserInfo, String), StoreError> {
        self.add_user_on(name, role, None)
    }

    /// Adds a user with a role on every project, or on `project` only (no other project is
    /// open to them); returns their `api` token.
    pub fn add_user_on(
        &mut self,
        name: &str,
        role: Role,
        project: Option<&str>,
    ) -> Result<(UserInfo, String), StoreError> {
        let name = check_name(name)?;
        if self.user(&name)?.is_some() {
            return Err(StoreError::UserExists(name));
        }
        let token = new_token()?;
        let base_role = if project.is_some() { None } else { Some(role) };
        self.write(|tx| {
            let now = unix_ms();
            tx.execute(
                "INSERT INTO users (name, role, created_ms) VALUES (?1, ?2, ?3)",
                params![name, base_role_text(base_role), now],
            )?;
            let id = tx.last_insert_rowid();
            if let Some(p) = project {
                tx.execute(
                    "INSERT INTO grants (user, project, role) VALUES (?1, ?2, ?3)",
                    params![id, p, role.as_str()],
                )?;
            }
            tx.execute(
                "INSERT INTO tokens (hash, user, kind, created_ms, expires_ms) VALUES (?1, ?2, 'api', ?3, NULL)",
                params![token_hash(&token), id, now],
            )?;
            Ok(())
        })?;
        let user = self.user(&name)?.ok_or(StoreError::UnknownUser(name))?;
        Ok((user, token))
    }

    /// Removes a user: their tokens and grants go with them.
    pub fn remove_user(&mut self, name: &str) -> Result<(), StoreError> {
        let n = self
            .conn
            .execute("DELETE FROM users WHERE name = ?1", params![name])
            .map_err(|e| self.sqlite(e))?;
        if n == 0 {
            return Err(StoreError::UnknownUser(name.to_string()));
        }
        Ok(())
    }

    /// Grants a user a role on one project (replacing an earlier grant there).
    pub fn grant(&mut self, name: &str, project: &str, role: Role) -> Result<(), StoreError> {
        let user = self
            .user(name)?
            .ok_or_else(|| StoreError::UnknownUser(name.to_string()))?;
        self.conn
            .execute(
                "INSERT OR REPLACE INTO grants (user, project, role) VALUES (?1, ?2, ?3)",
                params![user.id, project, role.as_str()],
            )
            .map_err(|e| self.sqlite(e))?;
        Ok(())
    }

    /// A user by name.
    pub fn user(&self, name: &str) -> Result<Option<UserInfo>, StoreError> {
        Ok(self.users()?.into_iter().find(|u| u.name == name))
    }

    /// Every user, by name.
    pub fn users(&self) -> Result<Vec<UserInfo>, StoreError> {
        let run = || -> rusqlite::Result<Vec<UserInfo>> {
            let mut q = self
                .conn
                .prepare("SELECT id, name, role, created_ms FROM users ORDER BY name")?;
            let mut users: Vec<UserInfo> = q
                .query_map([], |r| {
                    Ok(UserInfo {
                        id: r.get(0)?,
                        name: r.get(1)?,
                        role: base_role_of(&r.get::<_, String>(2)?)?,
                        grants: Vec::new(),
                        created_ms: r.get(3)?,
                    })
                })?
                .collect::<rusqlite::Result<_>>()?;
            let mut g = self
                .conn
                .prepare("SELECT user, project, role FROM grants ORDER BY project")?;
            let grants = g.query_map([], |r| {
                Ok((
                    r.get::<_, i64>(0)?,
                    r.get::<_, String>(1)?,
                    role_of(&r.get::<_, String>(2)?)?,
                ))
            })?;
            for grant in grants {
                let (user, project, role) = grant?;
                if let Some(u) = users.iter_mut().find(|u| u.id == user) {
                    u.grants.push((project, role));
                }
            }
            Ok(users)
        };
        run().map_err(|e| self.sqlite(e))
    }

    /// Whether the store has any user (a server with none lets nobody in, unless open).
    pub fn has_users(&self) -> Result<bool, StoreError> {
        let n: i64 = self
            .conn
            .query_row("SELECT COUNT(*) FROM users", [], |r| r.get(0))
            .map_err(|e| self.sqlite(e))?;
        Ok(n > 0)
    }

    /// Who a token belongs to, if it is known and not expired.
    pub fn authenticate(&self, token: &str) -> Result<Option<Credential>, StoreError> {
        let found: Option<(String, String, Option<i64>)> = self
            .conn
            .query_row(
                "SELECT u.name, t.kind, t.expires_ms FROM tokens t JOIN users u ON u.id = t.user
                 WHERE t.hash = ?1",
                params![token_hash(token)],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .optional()
            .map_err(|e| self.sqlite(e))?;
        let Some((name, kind, expires_ms)) = found else {
            return Ok(None);
        };
        if expires_ms.is_some_and(|e| e <= unix_ms()) {
            return Ok(None);
        }
        Ok(self.user(&name)?.map(|user| Credential {
            user,
            kind,
            expires_ms,
        }))
    }

    /// Makes a one-time invitation granting `role` (on `project`, or every project), valid
    /// `valid_ms` from now.
    pub fn invite(
        &mut self,
        role: Role,
        project: Option<&str>,
        valid_ms: i64,
    ) -> Result<Invitation, StoreError> {
        let token = new_token()?;
        let now = unix_ms();
        let expires_ms = now.saturating_add(valid_ms);
        self.conn
            .execute(
                "INSERT INTO invitations (hash, role, project, created_ms, expires_ms) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![token_hash(&token), role.as_str(), project, now, expires_ms],
            )
            .map_err(|e| self.sqlite(e))?;
        Ok(Invitation {
            token,
            role,
            project: project.map(str::to_string),
            expires_ms,
        })
    }

    /// Whether an invitation token is valid (known, unused, not expired): its role and
    /// project.
    pub fn invitation(&self, token: &str) -> Result<Option<(Role, Option<String>)>, StoreError> {
        let found: Option<(String, Option<String>, i64, Option<i64>)> = self
            .conn
            .query_row(
                "SELECT role, project, expires_ms, used_ms FROM invitations WHERE hash = ?1",
                params![token_hash(token)],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
            )
            .optional()
            .map_err(|e| self.sqlite(e))?;
        match found {
            Some((role, project, expires, None)) if expires > unix_ms() => {
                Ok(Role::parse(&role).map(|r| (r, project)))
            }
            _ => Ok(None),
        }
    }

    /// Redeems an invitation once: a new user `name` with its role (a grant when it is for
    /// one project, which is then the only one open to them), and a browser session token
    /// for them.
    pub fn redeem(&mut self, token: &str, name: &str) -> Result<(UserInfo, String), StoreError> {
        let name = check_name(name)?;
        let Some((role, project)) = self.invitation(token)? else {
            return Err(StoreError::BadInvitation);
        };
        if self.user(&name)?.is_some() {
            return Err(StoreError::UserExists(name));
        }
        let session = new_token()?;
        self.write(|tx| {
            let now = unix_ms();
            // Used at most once, even by two redemptions at the same moment.
            let claimed = tx.execute(
                "UPDATE invitations SET used_ms = ?1 WHERE hash = ?2 AND used_ms IS NULL AND expires_ms > ?1",
                params![now, token_hash(token)],
            )?;
            if claimed != 1 {
                return Err(StoreError::BadInvitation.into());
            }
            let base_role = if project.is_some() { None } else { Some(role) };
            tx.execute(
                "INSERT INTO users (name, role, created_ms) VALUES (?1, ?2, ?3)",
                params![name, base_role_text(base_role), now],
            )?;
            let id = tx.last_insert_rowid();
            if let Some(p) = &project {
                tx.execute(
                    "INSERT INTO grants (user, project, role) VALUES (?1, ?2, ?3)",
                    params![id, p, role.as_str()],
                )?;
            }
            tx.execute(
                "UPDATE invitations SET user = ?1 WHERE hash = ?2",
                params![id, token_hash(token)],
            )?;
            tx.execute(
                "INSERT INTO tokens (hash, user, kind, created_ms, expires_ms) VALUES (?1, ?2, 'session', ?3, ?4)",
                params![token_hash(&session), id, now, now + SESSION_DAYS * 86_400_000],
            )?;
            Ok(())
        })?;
        let user = self.user(&name)?.ok_or(StoreError::UnknownUser(name))?;
        Ok((user, session))
    }

    /// Ends a browser session (sign-out).
    pub fn end_session(&mut self, token: &str) -> Result<(), StoreError> {
        self.conn
            .execute(
                "DELETE FROM tokens WHERE hash = ?1 AND kind = 'session'",
                params![token_hash(token)],
            )
            .map_err(|e| self.sqlite(e))?;
        Ok(())
    }
}
