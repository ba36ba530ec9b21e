//! Protocol tests: the documented examples parse, every message round-trips, and no input
//! breaks the decoder.

use glam::Vec3;
use scene::Transform;

use super::*;
use crate::session::{Millis, Session, SessionConfig};

const DOC: &str = include_str!("../../../../docs/protocol.md");

/// The ```json client / ```json server blocks of docs/protocol.md.
fn examples(tag: &str) -> Vec<String> {
    let fence = format!("```json {tag}");
    let mut out = Vec::new();
    let mut lines = DOC.lines();
    while let Some(line) = lines.next() {
        if line.trim() == fence {
            let block: Vec<&str> = lines.by_ref().take_while(|l| l.trim() != "```").collect();
            out.push(block.join("\n"));
        }
    }
    out
}

#[test]
fn every_documented_client_message_decodes_and_round_trips() {
    let all = examples("client");
    assert!(all.len() >= 10, "{} client examples", all.len());
    for text in all {
        let message = decode_client(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let again = serde_json::to_string(&message).unwrap();
        assert_eq!(decode_client(&again).unwrap(), message);
    }
}

#[test]
fn every_documented_server_message_decodes_and_round_trips() {
    let all = examples("server");
    assert!(all.len() >= 8, "{} server examples", all.len());
    for text in all {
        let message: ServerMessage =
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let again = encode_server(&message);
        assert_eq!(
            serde_json::from_str::<ServerMessage>(&again).unwrap(),
            message
        );
    }
}

fn room() -> scene::Scene {
    let text = "#VRML V2.0 utf8\nDEF Room Transform { children [ DEF Chair Transform { children [ Shape { geometry Box { } } ] } ] }\n";
    let world = vrml97::load_str("room.wrl", text, &Default::default()).unwrap();
    scene::vrml::from_world(&world, None, &Default::default()).unwrap()
}

#[test]
fn messages_built_from_a_real_session_round_trip() {
    let mut s = Session::new(room(), SessionConfig::default());
    let (ana, mut events) = s.join("Ana", Role::Participant, Millis(0)).unwrap();
    let order = crate::session::Order::Move {
        object: "Chair".into(),
        transform: Transform::from_translation(Vec3::new(1.0, 0.0, 0.5)),
    };
    let accepted = s.submit(ana, order.clone(), Millis(1)).unwrap();
    events.extend(accepted.events.clone());
    events.extend(s.record_texture("Chair#0", 1, Some(1), Millis(2)));
    let mut server = vec![
        ServerMessage::Welcome {
            v: VERSION,
            user: ana,
            role: Role::Participant,
            epoch: "0123456789abcdef".into(),
            snapshot: Some(Box::new(s.snapshot())),
            resumed: false,
        },
        ServerMessage::Welcome {
            v: VERSION,
            user: ana,
            role: Role::Participant,
            epoch: "0123456789abcdef".into(),
            snapshot: None,
            resumed: true,
        },
        ServerMessage::Accepted {
            id: 9,
            revision: accepted.revision,
        },
        ServerMessage::Error {
            id: Some(9),
            code: ErrorCode::Leased,
            reason: "'Chair' is held by Bob".into(),
        },
        ServerMessage::Pong { id: u64::MAX },
    ];
    server.extend(
        events
            .into_iter()
            .map(|event| ServerMessage::Event { event }),
    );
    for m in server {
        let text = encode_server(&m);
        assert_eq!(
            serde_json::from_str::<ServerMessage>(&text).unwrap(),
            m,
            "{text}"
        );
    }
    let client = [
        ClientMessage::Hello {
            v: VERSION,
            name: "Ana".into(),
            role: None,
            token: Some("ab".repeat(32)),
            resume: Some(crate::protocol::Resume {
                epoch: "e".into(),
                revision: 7,
            }),
        },
        ClientMessage::Order { id: 1, order },
        ClientMessage::Ping { id: 0 },
        ClientMessage::Bye,
    ];
    for m in client {
        let text = serde_json::to_string(&m).unwrap();
        assert_eq!(decode_client(&text).unwrap(), m, "{text}");
    }
}

#[test]
fn hello_without_a_role_is_accepted() {
    let m = decode_client(r#"{"type":"hello","v":1,"name":"Ana"}"#).unwrap();
    assert_eq!(
        m,
        ClientMessage::Hello {
            v: 1,
            name: "Ana".into(),
            role: None,
            token: None,
            resume: None,
        }
    );
}

#[test]
fn bad_input_is_refused_with_a_code_never_a_panic() {
    let malformed = [
        "",
        "not json",
        "{}",
        "[]",
        "null",
        r#"{"type":"warp"}"#,
        r#"{"type":"hello","v":1}"#,
        r#"{"type":"ping","id":1,"extra":2}"#,
        r#"{"type":"ping","id":"one"}"#,
        r#"{"type":"ping","id":-1}"#,
        r#"{"type":"ping","id":1.5}"#,
        r#"{"type":"order","id":1,"order":{"type":"teleport"}}"#,
        r#"{"type":"order","id":1,"order":{"type":"move","object":"Chair"}}"#,
        r#"{"type":"order","id":1,"order":{"type":"set-role","user":1,"role":"god"}}"#,
        r#"{"type":"hello","v":1,"name":"Ana"} trailing"#,
        // Unknown fields inside an order, its transform, patch or camera pose.
        r#"{"type":"order","id":1,"order":{"type":"remove","object":"Chair","force":true}}"#,
        r#"{"type":"order","id":1,"order":{"type":"move","object":"Chair","transform":{"translation":[0,0,0],"rotation":[0,0,0,1],"scale":[1,1,1],"scale_orientation":[0,0,0,1],"center":[0,0,0],"skew":1}}}"#,
        r#"{"type":"order","id":1,"order":{"type":"set-material","target":"Oak","patch":{"reflectance":[0.5,0.5,0.5],"glow":1}}}"#,
        r#"{"type":"order","id":1,"order":{"type":"set-light","object":"Lamp","patch":{"on":true,"volume":11}}}"#,
        "{\"type\":\"chat\",\"text\":\"\u{0}\"}",
    ];
    for text in malformed {
        let e = decode_client(text).expect_err(text);
        assert_eq!(e.code, ErrorCode::Malformed, "{text}: {e}");
        assert!(matches!(
            e.reply(),
            ServerMessage::Error {
                id: None,
                code: ErrorCode::Malformed,
                ..
            }
        ));
    }
    // Deep nesting hits serde_json's recursion limit, not the stack.
    let deep = format!(
        r#"{{"type":"order","id":1,"order":{}{}}}"#,
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    assert_eq!(decode_client(&deep).unwrap_err().code, ErrorCode::Malformed);
    // Oversized: refused before parsing.
    let big = format!(
        r#"{{"type":"hello","v":1,"name":"{}"}}"#,
        "a".repeat(MAX_MESSAGE_BYTES)
    );
    assert_eq!(decode_client(&big).unwrap_err().code, ErrorCode::TooLarge);
    let v2 = decode_client(r#"{"type":"hello","v":2,"name":"Ana"}"#).unwrap_err();
    assert_eq!(v2.code, ErrorCode::UnsupportedVersion);
}

#[test]
fn error_codes_keep_their_wire_names() {
    for code in ErrorCode::ALL {
        assert_eq!(
            serde_json::to_value(code).unwrap(),
            serde_json::Value::String(code.as_str().into())
        );
    }
    // docs/protocol.md's table lists every code, in order.
    let doc = include_str!("../../../../docs/protocol.md");
    let table = doc
        .split("Error codes:")
        .nth(1)
        .expect("the error-code table");
    let listed: Vec<&str> = table
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .collect();
    let names: Vec<&str> = ErrorCode::ALL.iter().map(|c| c.as_str()).collect();
    assert_eq!(listed, names);
}
