//! Fuzz target: arbitrary bytes (lossy UTF-8) as a client message must never panic the
//! decoder (`provis::protocol::decode_client`); a message it accepts must encode and decode
//! back to itself.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(message) = provis::protocol::decode_client(&text) {
        let again = serde_json::to_string(&message).expect("an accepted message encodes");
        let back = provis::protocol::decode_client(&again).expect("an encoded message decodes");
        // NaN never gets this far (JSON has none), so equality is meaningful.
        assert_eq!(back, message, "round trip changed {text}");
    }
});
