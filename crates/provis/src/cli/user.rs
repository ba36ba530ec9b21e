//! `provis user add|list|remove|grant|invite --data DIR`: the accounts of a data folder's
//! store (issue #23). A token or a link is printed once, as the **last line** of standard
//! output; the store keeps only its hash.

use std::path::PathBuf;
use std::process::ExitCode;

use provis::session::Role;
use provis::store::Store;

use super::serve::RoleArg;

/// `provis user`'s sub-commands.
#[derive(clap::Subcommand, Debug)]
pub enum UserCommand {
    /// Add a user with a role on every project (a grant changes it on one), or on one
    /// project only; prints their token (for `Authorization: Bearer` and the WebSocket
    /// `hello`) as the last line.
    Add {
        /// The user's name (the avatar's).
        name: String,
        /// Their role.
        #[arg(long)]
        role: RoleArg,
        /// Only on this project: no other project of the store is open to them.
        #[arg(long)]
        project: Option<String>,
        #[command(flatten)]
        data: DataArg,
    },
    /// List the users, their roles and grants.
    List {
        /// One JSON object per user, one per line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        data: DataArg,
    },
    /// Remove a user: their tokens and sessions stop working at once (within 5 s on a
    /// running server).
    Remove {
        /// The user's name.
        name: String,
        #[command(flatten)]
        data: DataArg,
    },
    /// Give a user a role on one project (more or less than their role elsewhere).
    Grant {
        /// The user's name.
        name: String,
        /// The project.
        project: String,
        /// The role there.
        #[arg(long)]
        role: RoleArg,
        #[command(flatten)]
        data: DataArg,
    },
    /// Make a one-time invitation; prints its link as the last line. Whoever opens it
    /// chooses a name and is signed in (a session cookie) with the role.
    Invite {
        /// The role it grants.
        #[arg(long)]
        role: RoleArg,
        /// Only on this project (no other is open to them); every project when absent.
        #[arg(long)]
        project: Option<String>,
        /// How long it stays valid: `30m`, `12h`, `7d`.
        #[arg(long, default_value = "7d", value_parser = parse_duration_ms)]
        expires: i64,
        /// The server's address as users reach it.
        #[arg(long, default_value = "http://127.0.0.1:8080")]
        url: String,
        #[command(flatten)]
        data: DataArg,
    },
}

/// The data folder.
#[derive(clap::Args, Debug)]
pub struct DataArg {
    /// The data folder holding the store (made if absent).
    #[arg(long, value_name = "DIR", default_value = "provis-data")]
    pub data: PathBuf,
}

/// `30m`, `12h`, `7d`, `90s` as milliseconds.
fn parse_duration_ms(text: &str) -> Result<i64, String> {
    let err = || format!("'{text}': a duration is a whole number and a unit: 90s, 30m, 12h, 7d");
    let unit = text.chars().last().ok_or_else(err)?;
    let n: i64 = text[..text.len() - unit.len_utf8()]
        .parse()
        .map_err(|_| err())?;
    let ms = match unit {
        's' => 1_000,
        'm' => 60_000,
        'h' => 3_600_000,
        'd' => 86_400_000,
        _ => return Err(err()),
    };
    if n <= 0 {
        return Err(err());
    }
    n.checked_mul(ms).ok_or_else(err)
}

/// Runs `provis user …`.
pub fn run(command: UserCommand) -> anyhow::Result<ExitCode> {
    match command {
        UserCommand::Add {
            name,
            role,
            project,
            data,
        } => {
            let mut store = Store::open(&data.data)?;
            let role = Role::from(role);
            let (user, token) = store.add_user_on(&name, role, project.as_deref())?;
            eprintln!(
                "added {} ({} on {}); their token follows, shown once:",
                user.name,
                role.as_str(),
                project.as_deref().unwrap_or("every project")
            );
            println!("{token}");
        }
        UserCommand::List { json, data } => {
            let store = Store::open(&data.data)?;
            for u in store.users()? {
                if json {
                    println!("{}", serde_json::to_string(&u)?);
                } else {
                    let grants: Vec<String> = u
                        .grants
                        .iter()
                        .map(|(p, r)| format!("{} on {p}", r.as_str()))
                        .collect();
                    let grants = if grants.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", grants.join(", "))
                    };
                    let role = u.role.map_or("none", Role::as_str);
                    println!("{:<24} {role}{grants}", u.name);
                }
            }
        }
        UserCommand::Remove { name, data } => {
            Store::open(&data.data)?.remove_user(&name)?;
            eprintln!("removed {name}");
        }
        UserCommand::Grant {
            name,
            project,
            role,
            data,
        } => {
            Store::open(&data.data)?.grant(&name, &project, Role::from(role))?;
            eprintln!("{name} is a {} on {project}", Role::from(role).as_str());
        }
        UserCommand::Invite {
            role,
            project,
            expires,
            url,
            data,
        } => {
            let mut store = Store::open(&data.data)?;
            let inv = store.invite(Role::from(role), project.as_deref(), expires)?;
            eprintln!(
                "an invitation as {} on {}, valid {} h, for one person; its link follows:",
                inv.role.as_str(),
                project.as_deref().unwrap_or("every project"),
                expires / 3_600_000
            );
            println!("{}", invitation_link(&url, &inv.token));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `URL/invite/TOKEN`.
pub fn invitation_link(url: &str, token: &str) -> String {
    format!("{}/invite/{token}", url.trim_end_matches('/'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_read() {
        assert_eq!(parse_duration_ms("7d"), Ok(7 * 86_400_000));
        assert_eq!(parse_duration_ms("30m"), Ok(1_800_000));
        assert_eq!(parse_duration_ms("90s"), Ok(90_000));
        for bad in ["", "7", "d", "-1h", "0d", "7w", "1.5h"] {
            assert!(parse_duration_ms(bad).is_err(), "{bad}");
        }
        assert_eq!(invitation_link("http://h:1/", "ab"), "http://h:1/invite/ab");
    }
}
