//! Fuzz target: arbitrary bytes as a sequence of orders from users of every role on a
//! small room (`provis::session::drive`): nothing may panic, and every invariant the driver
//! checks after each order (revisions, refused orders changing nothing, leases, the scene's
//! arena, viewers changing nothing) must hold.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = provis::session::drive::run(data) {
        panic!("{e}");
    }
});
