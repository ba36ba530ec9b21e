//! Project leases in JetStream KV (`viper::nats::lease`, feature `nats`) against a real
//! `nats-server`: exclusion among concurrent contenders, renewal, lapse and take-over with
//! a larger fencing token, loss, release, a server restart, malformed values. Each test
//! starts its own server; without `nats-server` they print `skipped: nats-server not found`
//! and pass, except under `CI=true`. Short ttls, and polls with deadlines instead of sleeps.

use std::future::Future;
use std::time::{Duration, Instant};

use viper::nats::lease::{Fence, Lease, LeaseError, Leases, DEFAULT_BUCKET};
use viper::nats::testing::NatsServer;

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime")
}

/// Runs a test body on a fresh runtime against a fresh server, or skips.
fn with_server<F, Fut>(body: F)
where
    F: FnOnce(NatsServer) -> Fut,
    Fut: Future<Output = ()>,
{
    let Some(server) = NatsServer::start_or_skip() else {
        return;
    };
    runtime().block_on(body(server));
}

async fn client(server: &NatsServer) -> async_nats::Client {
    async_nats::ConnectOptions::new()
        .max_reconnects(None)
        .reconnect_delay_callback(|_| Duration::from_millis(50))
        .connect(server.url())
        .await
        .expect("connect")
}

async fn leases(server: &NatsServer, ttl: Duration) -> Leases {
    Leases::open(&client(server).await, ttl)
        .await
        .expect("open")
        .with_timeout(Duration::from_secs(2))
}

/// Polls `probe` every 20 ms until it returns `Some`, at most `within`.
async fn until<T, Fut: Future<Output = Option<T>>>(
    what: &str,
    within: Duration,
    mut probe: impl FnMut() -> Fut,
) -> T {
    let deadline = Instant::now() + within;
    loop {
        if let Some(value) = probe().await {
            return value;
        }
        assert!(Instant::now() < deadline, "{what}: not within {within:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Eight contenders, each with its own connection (as eight processes), race for each of
/// three projects, then for each again once released: exactly one wins each race, the
/// others are told who holds it, and tokens grow.
#[test]
fn exactly_one_of_eight_concurrent_contenders_wins() {
    with_server(|server| async move {
        let mut contenders = Vec::new();
        for _ in 0..8 {
            contenders.push(leases(&server, Duration::from_secs(10)).await);
        }
        // Fresh keys, then the same keys again after a release (a race on the delete
        // marker's revision).
        let mut tokens = Vec::new();
        let mut winners = Vec::new();
        for project in ["p0", "p1", "p2", "p0", "p1", "p2"] {
            if let Some(i) = winners.iter().position(|l: &Lease| l.project() == project) {
                let lease = winners.swap_remove(i);
                lease.release().await.unwrap();
            }
            let barrier = std::sync::Arc::new(tokio::sync::Barrier::new(8));
            let tasks: Vec<_> = contenders
                .iter()
                .enumerate()
                .map(|(i, leases)| {
                    let (leases, barrier) = (leases.clone(), barrier.clone());
                    tokio::spawn(async move {
                        barrier.wait().await;
                        leases.acquire(project, &format!("worker-{i}")).await
                    })
                })
                .collect();
            let mut won = Vec::new();
            let mut held = Vec::new();
            for task in tasks {
                match task.await.unwrap() {
                    Ok(lease) => won.push(lease),
                    Err(LeaseError::Held { by, token, .. }) => held.push((by, token)),
                    Err(e) => panic!("{project}: {e}"),
                }
            }
            assert_eq!(won.len(), 1, "{project}: {won:?}");
            let winner = won.pop().unwrap();
            assert_eq!(held.len(), 7);
            for (by, token) in held {
                assert_eq!((by.as_str(), token), (winner.holder(), winner.token()));
            }
            let current = contenders[0].current(project).await.unwrap().unwrap();
            assert_eq!(current.holder, winner.holder());
            assert_eq!(current.token, winner.token());
            tokens.push(winner.token());
            winners.push(winner);
        }
        assert!(tokens.windows(2).all(|w| w[0] < w[1]), "{tokens:?}");
    });
}

/// A kept lease outlives many ttls; meanwhile nobody else gets it, and its token stays.
#[test]
fn renewal_keeps_the_lease() {
    with_server(|server| async move {
        // (renewals every ttl/3: 2 s leaves a loaded machine room to be late)
        let ttl = Duration::from_secs(2);
        let (a, b) = (leases(&server, ttl).await, leases(&server, ttl).await);
        let lease = a.acquire("office3", "a").await.unwrap();
        let (token, first) = (lease.token(), lease.revision());
        let keeper = lease.keep_alive();
        let until = Instant::now() + ttl * 4;
        while Instant::now() < until {
            match b.acquire("office3", "b").await {
                Err(LeaseError::Held { by, token: t, .. }) => {
                    assert_eq!((by.as_str(), t), ("a", token))
                }
                other => panic!("{other:?}"),
            }
            assert!(keeper.is_held());
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        assert_eq!(keeper.token(), token);
        assert!(keeper.revision().unwrap() > first, "renewed");
        assert!(keeper.loss().is_none());
        keeper.release().await.unwrap();
    });
}

/// Manual renewal too: `renew` moves the revision, keeps the token, and restarts the ttl.
#[test]
fn renew_restarts_the_ttl() {
    with_server(|server| async move {
        let ttl = Duration::from_millis(500);
        let a = leases(&server, ttl).await;
        let mut lease = a.acquire("p", "a").await.unwrap();
        for _ in 0..4 {
            tokio::time::sleep(ttl / 3).await;
            let before = lease.revision();
            lease.renew().await.unwrap();
            assert!(lease.revision() > before);
            assert!(lease.valid_for() > ttl / 2, "{:?}", lease.valid_for());
        }
        assert_eq!(a.current("p").await.unwrap().unwrap().token, lease.token());
    });
}

/// A holder that stops renewing (dropped without release, its connection closed: as after
/// `kill -9`) lapses after the ttl, and exactly one of four waiting contenders takes the
/// project, with a larger fencing token.
#[test]
fn a_holder_that_stops_renewing_lapses_and_exactly_one_other_takes_over() {
    with_server(|server| async move {
        let ttl = Duration::from_millis(500);
        let dead = {
            let a = leases(&server, ttl).await;
            let acquired = Instant::now();
            let lease = a.acquire("office3", "dead").await.unwrap();
            (lease.token(), acquired)
        }; // the lease and its connection are gone, unreleased
        let (dead_token, acquired) = dead;
        let mut contenders = Vec::new();
        for i in 0..4 {
            let leases = leases(&server, ttl).await;
            contenders.push(tokio::spawn(async move {
                let deadline = Instant::now() + Duration::from_secs(10);
                loop {
                    match leases.acquire("office3", &format!("c{i}")).await {
                        Ok(lease) => return Ok(lease),
                        Err(LeaseError::Held { by, token, .. }) if by == "dead" => {
                            assert_eq!(token, dead_token);
                        }
                        Err(e @ LeaseError::Held { .. }) => return Err(e),
                        Err(e) => panic!("{e}"),
                    }
                    assert!(Instant::now() < deadline, "the lease never lapsed");
                    tokio::time::sleep(Duration::from_millis(20)).await;
                }
            }));
        }
        let mut won = Vec::new();
        let mut lost = Vec::new();
        for task in contenders {
            match task.await.unwrap() {
                Ok(lease) => won.push(lease),
                Err(LeaseError::Held { by, token, .. }) => lost.push((by, token)),
                Err(e) => panic!("{e}"),
            }
        }
        let lapsed_after = acquired.elapsed();
        assert_eq!(won.len(), 1, "{won:?}");
        let winner = &won[0];
        assert!(winner.token() > dead_token);
        assert!(lapsed_after >= ttl, "lapsed after {lapsed_after:?} < ttl");
        eprintln!("a ttl of {ttl:?}: taken over {lapsed_after:?} after the acquisition");
        for (by, token) in lost {
            assert_eq!((by.as_str(), token), (winner.holder(), winner.token()));
        }
    });
}

/// `renew` by a holder whose lease was taken over is `Lost`; so is `release`.
#[test]
fn renew_after_a_take_over_is_lost() {
    with_server(|server| async move {
        let ttl = Duration::from_millis(300);
        let (a, b) = (leases(&server, ttl).await, leases(&server, ttl).await);
        let mut stale = a.acquire("p", "a").await.unwrap();
        let fresh = until("b takes over", Duration::from_secs(10), || async {
            b.acquire("p", "b").await.ok()
        })
        .await;
        assert!(fresh.token() > stale.token());
        match stale.renew().await {
            Err(LeaseError::Lost { token, reason, .. }) => {
                assert_eq!(token, stale.token());
                assert!(reason.contains("b holds it"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            stale.release().await,
            Err(LeaseError::Lost { .. })
        ));
        // The new holder is untouched.
        assert_eq!(b.current("p").await.unwrap().unwrap().holder, "b");
    });
}

/// A lapse (nobody took it) is `Lost` too: the holder cannot tell and must stop.
#[test]
fn renew_after_a_lapse_is_lost() {
    with_server(|server| async move {
        let ttl = Duration::from_millis(300);
        let a = leases(&server, ttl).await;
        let mut lease = a.acquire("p", "a").await.unwrap();
        until("it lapses", Duration::from_secs(10), || async {
            a.current("p").await.unwrap().is_none().then_some(())
        })
        .await;
        assert!(lease.valid_for().is_zero());
        assert!(matches!(lease.renew().await, Err(LeaseError::Lost { .. })));
    });
}

/// A keeper whose lease is overwritten by someone else reports it lost within a ttl.
#[test]
fn a_keeper_reports_a_loss() {
    with_server(|server| async move {
        let ttl = Duration::from_millis(450);
        let nats = client(&server).await;
        let a = Leases::open(&nats, ttl).await.unwrap();
        let keeper = a.acquire("p", "a").await.unwrap().keep_alive();
        let store = async_nats::jetstream::new(nats)
            .get_key_value(DEFAULT_BUCKET)
            .await
            .unwrap();
        store
            .put("p", br#"{"holder":"intruder"}"#.to_vec().into())
            .await
            .unwrap();
        let noticed = Instant::now();
        let loss = tokio::time::timeout(ttl * 2, keeper.lost())
            .await
            .expect("noticed within two ttls");
        assert!(matches!(loss, LeaseError::Lost { .. }), "{loss}");
        assert!(!keeper.is_held());
        eprintln!("loss noticed after {:?}", noticed.elapsed());
        assert!(matches!(
            keeper.release().await,
            Err(LeaseError::Lost { .. })
        ));
    });
}

/// A released lease is free at once (no waiting for the ttl), with a larger token.
#[test]
fn release_frees_at_once() {
    with_server(|server| async move {
        let ttl = Duration::from_secs(30);
        let (a, b) = (leases(&server, ttl).await, leases(&server, ttl).await);
        let first = a.acquire("p", "a").await.unwrap();
        let token = first.token();
        assert!(matches!(
            b.acquire("p", "b").await,
            Err(LeaseError::Held { .. })
        ));
        first.release().await.unwrap();
        assert_eq!(a.current("p").await.unwrap(), None);
        let second = b.acquire("p", "b").await.unwrap();
        assert!(second.token() > token);
        // Through a keeper as well.
        let keeper = second.keep_alive();
        let token = keeper.token();
        keeper.release().await.unwrap();
        let third = a.acquire("p", "a").await.unwrap();
        assert!(third.token() > token);
    });
}

/// The leases are on disk: after a server restart (shorter than the ttl) the holder still
/// holds, others are still refused, renewals go on; tokens keep growing.
#[test]
fn a_server_restart_keeps_the_lease() {
    let Some(mut server) = NatsServer::start_or_skip() else {
        return;
    };
    runtime().block_on(async move {
        let ttl = Duration::from_secs(6);
        let (a, b) = (leases(&server, ttl).await, leases(&server, ttl).await);
        let keeper = a.acquire("office3", "a").await.unwrap().keep_alive();
        let token = keeper.token();
        // The runtime's workers go on (the keeper fails to renew meanwhile).
        server.restart().expect("restart");
        let info = until(
            "the bucket answers again",
            Duration::from_secs(10),
            || async { b.current("office3").await.ok() },
        )
        .await
        .expect("the lease survived");
        assert_eq!((info.holder.as_str(), info.token), ("a", token));
        assert!(matches!(
            b.acquire("office3", "b").await,
            Err(LeaseError::Held { .. })
        ));
        let renewed = keeper.revision().unwrap();
        until(
            "renewed after the restart",
            Duration::from_secs(10),
            || async { (keeper.revision() > Some(renewed)).then_some(()) },
        )
        .await;
        assert!(keeper.is_held());
        keeper.release().await.unwrap();
        let next = b.acquire("office3", "b").await.unwrap();
        assert!(next.token() > token);
    });
}

/// What is in a key but is not a lease is a typed error, never a panic, and lapses.
#[test]
fn malformed_values_are_typed_errors() {
    with_server(|server| async move {
        let ttl = Duration::from_millis(400);
        let nats = client(&server).await;
        let a = Leases::open(&nats, ttl).await.unwrap();
        let store = async_nats::jetstream::new(nats)
            .get_key_value(DEFAULT_BUCKET)
            .await
            .unwrap();
        for (project, raw) in [
            ("a", &b"not json"[..]),
            ("b", br#"{"holder":""}"#),
            ("c", br#"{"holder":7}"#),
            ("d", br#"{"holder":"x","token":999999}"#),
            ("f", br#"{"holder":"x","token":0}"#),
            ("g", br#"["holder"]"#),
            ("e", b""),
        ] {
            let revision = store.put(project, raw.to_vec().into()).await.unwrap();
            match a.acquire(project, "me").await {
                Err(LeaseError::Malformed {
                    project: p,
                    revision: r,
                    ..
                }) => {
                    assert_eq!((p.as_str(), r), (project, revision));
                }
                other => panic!("{project}: {other:?}"),
            }
            assert!(matches!(
                a.current(project).await,
                Err(LeaseError::Malformed { .. })
            ));
        }
        // Like any lease, they lapse.
        until(
            "the malformed value lapses",
            Duration::from_secs(10),
            || async { a.acquire("a", "me").await.ok() },
        )
        .await;
    });
}

/// Bad names and ttls, and a bucket opened with another ttl than it has.
#[test]
fn invalid_arguments_and_ttl_mismatch() {
    with_server(|server| async move {
        let nats = client(&server).await;
        let a = Leases::open(&nats, Duration::from_secs(1)).await.unwrap();
        assert!(matches!(
            Leases::open(&nats, Duration::from_secs(2)).await,
            Err(LeaseError::TtlMismatch { .. })
        ));
        assert!(matches!(
            Leases::open_bucket(&nats, "other", Duration::from_millis(10)).await,
            Err(LeaseError::InvalidTtl(_))
        ));
        assert!(matches!(
            Leases::open_bucket(&nats, "a.b", Duration::from_secs(1)).await,
            Err(LeaseError::InvalidName(_))
        ));
        let other = Leases::open_bucket(&nats, "other", Duration::from_secs(2))
            .await
            .unwrap();
        assert_eq!(
            (other.bucket(), other.ttl()),
            ("other", Duration::from_secs(2))
        );
        for (project, holder) in [
            ("a.b", "me"),
            ("", "me"),
            ("p", ""),
            ("p", &*"x".repeat(257)),
        ] {
            assert!(
                matches!(
                    a.acquire(project, holder).await,
                    Err(LeaseError::InvalidName(_))
                ),
                "{project:?} {holder:?}"
            );
        }
    });
}

/// Not a test by itself: the holder process of
/// [`a_holder_process_killed_with_sigkill_loses_its_lease`], which runs this test binary again
/// with `VIPER_LEASE_CHILD_URL` set. Without it, it does nothing.
#[test]
fn child_process_holding_a_lease() {
    let Ok(url) = std::env::var("VIPER_LEASE_CHILD_URL") else {
        return;
    };
    let ttl = Duration::from_millis(
        std::env::var("VIPER_LEASE_CHILD_TTL_MS")
            .ok()
            .and_then(|ms| ms.parse().ok())
            .unwrap_or(500),
    );
    runtime().block_on(async move {
        let nats = async_nats::connect(url).await.expect("connect");
        let leases = Leases::open(&nats, ttl).await.expect("open");
        let keeper = leases
            .acquire("office3", "child")
            .await
            .expect("acquire")
            .keep_alive();
        println!("lease-child token {}", keeper.token());
        use std::io::Write;
        let _ = std::io::stdout().flush();
        // Work until killed.
        let loss = keeper.lost().await;
        panic!("the child lost its lease: {loss}");
    });
}

/// A holder in another process, renewing, keeps the lease; killed with SIGKILL (no release,
/// no goodbye), its lease lapses within a ttl of its last renewal and a contender here takes
/// the project with a larger token.
#[test]
fn a_holder_process_killed_with_sigkill_loses_its_lease() {
    with_server(|server| async move {
        let ttl = Duration::from_millis(600);
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "lease::child_process_holding_a_lease",
                "--nocapture",
                "--test-threads",
                "1",
            ])
            .env("VIPER_LEASE_CHILD_URL", server.url())
            .env("VIPER_LEASE_CHILD_TTL_MS", ttl.as_millis().to_string())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn the holder process");
        let stdout = child.stdout.take().unwrap();
        let mut child = KillOnDrop(child);
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            use std::io::BufRead;
            for line in std::io::BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
            {
                // (After the harness's `test … ... ` on the same line.)
                if let Some((_, token)) = line.split_once("lease-child token ") {
                    let _ = tx.send(token.trim().parse::<u64>().unwrap());
                }
            }
        });
        let token = tokio::task::spawn_blocking(move || rx.recv_timeout(Duration::from_secs(30)))
            .await
            .unwrap()
            .expect("the holder process acquired the lease");
        let b = leases(&server, ttl).await;
        // It renews from its own process: still held after three ttls.
        let until_time = Instant::now() + ttl * 3;
        while Instant::now() < until_time {
            match b.acquire("office3", "b").await {
                Err(LeaseError::Held { by, token: t, .. }) => {
                    assert_eq!((by.as_str(), t), ("child", token));
                }
                other => panic!("{other:?}"),
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        assert!(b.current("office3").await.unwrap().unwrap().revision > token);
        child.0.kill().expect("SIGKILL");
        let killed = Instant::now();
        let _ = child.0.wait();
        let taken = until("b takes over", Duration::from_secs(10), || async {
            b.acquire("office3", "b").await.ok()
        })
        .await;
        let after = killed.elapsed();
        assert!(taken.token() > token);
        assert!(after <= ttl + Duration::from_secs(3), "{after:?}");
        eprintln!("holder killed: taken over {after:?} later (ttl {ttl:?})");
    });
}

/// A child process, killed (SIGKILL) when dropped, so that a failing test leaves none behind.
struct KillOnDrop(std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Tokens keep growing across a server restart even when every lease had lapsed and the
/// bucket's stream was empty.
#[test]
fn tokens_grow_across_a_restart_of_an_empty_bucket() {
    let Some(mut server) = NatsServer::start_or_skip() else {
        return;
    };
    runtime().block_on(async move {
        let ttl = Duration::from_millis(300);
        let nats = client(&server).await;
        let a = Leases::open(&nats, ttl).await.unwrap();
        let lease = a.acquire("p", "a").await.unwrap();
        let token = lease.token();
        lease.release().await.unwrap();
        let jetstream = async_nats::jetstream::new(nats);
        until("the stream is empty", Duration::from_secs(10), || async {
            let mut stream = jetstream.get_stream("KV_provis_leases").await.ok()?;
            let info = stream.info().await.ok()?;
            (info.state.messages == 0).then_some(())
        })
        .await;
        server.restart().expect("restart");
        let next = until(
            "acquired after the restart",
            Duration::from_secs(10),
            || async { a.acquire("p", "a").await.ok() },
        )
        .await;
        assert!(next.token() > token + 1, "{} after {token}", next.token());
    });
}

/// With the server gone, a keeper reports its lease lost once the lease's validity runs out
/// (a renewal waiting for an answer does not delay it), and `is_held` turns false.
#[test]
fn a_keeper_cut_off_from_the_server_reports_a_loss_within_the_ttl() {
    let Some(mut server) = NatsServer::start_or_skip() else {
        return;
    };
    runtime().block_on(async move {
        let ttl = Duration::from_millis(600);
        // A long operation timeout: the keeper must not wait for it.
        let a = leases(&server, ttl)
            .await
            .with_timeout(Duration::from_secs(10));
        let keeper = a.acquire("p", "a").await.unwrap().keep_alive();
        let start = Instant::now();
        server.kill();
        let loss = tokio::time::timeout(ttl * 2, keeper.lost())
            .await
            .expect("the loss reported within the ttl");
        assert!(matches!(loss, LeaseError::Lost { .. }), "{loss}");
        assert!(!keeper.is_held() && keeper.valid_for().is_zero());
        assert!(
            start.elapsed() <= ttl + Duration::from_millis(300),
            "{:?}",
            start.elapsed()
        );
        eprintln!("cut off: loss reported after {:?}: {loss}", start.elapsed());
    });
}

/// The synchronous way, as a worker built on the [`viper::nats::Nats`] transport would: the
/// futures run on the transport's runtime from a plain thread, the keeper too. A stale
/// holder's token is refused by a [`Fence`].
#[test]
fn leases_from_a_plain_thread_on_a_nats_transports_runtime() {
    let Some(server) = NatsServer::start_or_skip() else {
        return;
    };
    let nats = viper::nats::Nats::connect(&server.url(), "office3").expect("connect");
    let rt = nats.runtime();
    let ttl = Duration::from_millis(400);
    let leases = rt.block_on(Leases::open(nats.client(), ttl)).unwrap();
    let old = rt.block_on(leases.acquire("office3", "old")).unwrap();
    let old_token = old.token();
    drop(old); // stops renewing
    let deadline = Instant::now() + Duration::from_secs(10);
    let keeper = loop {
        match rt.block_on(leases.acquire("office3", "new")) {
            Ok(lease) => break lease.keep_alive_on(rt),
            Err(LeaseError::Held { .. }) => {}
            Err(e) => panic!("{e}"),
        }
        assert!(Instant::now() < deadline, "never lapsed");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut fence = Fence::new();
    assert!(fence.admit("office3", old_token), "nothing newer seen yet");
    assert!(fence.admit("office3", keeper.token()));
    assert!(fence.admit("office3", keeper.token()), "the holder again");
    assert!(!fence.admit("office3", old_token), "the stale holder");
    assert!(fence.admit("other", 1), "per project");
    assert_eq!(fence.highest("office3"), Some(keeper.token()));
    std::thread::sleep(ttl * 2);
    assert!(keeper.is_held());
    rt.block_on(keeper.release()).unwrap();
}

/// A standby contender waiting for a dead holder's lease gets it soon after the ttl, and one
/// that gives up is told who holds it.
#[test]
fn acquire_waiting_takes_a_lapsed_lease_or_says_who_holds_it() {
    with_server(|server| async move {
        let ttl = Duration::from_millis(400);
        let (a, b) = (leases(&server, ttl).await, leases(&server, ttl).await);
        let start = Instant::now();
        let dead = a.acquire("p", "dead").await.unwrap();
        let dead_token = dead.token();
        drop(dead);
        let lease = b
            .acquire_waiting("p", "standby", Duration::from_secs(10))
            .await
            .unwrap();
        let after = start.elapsed();
        assert!(lease.token() > dead_token);
        assert!(after >= ttl && after < ttl * 3, "{after:?}");
        let keeper = lease.keep_alive();
        let started = Instant::now();
        match a.acquire_waiting("p", "late", ttl * 2).await {
            Err(LeaseError::Held { by, .. }) => assert_eq!(by, "standby"),
            other => panic!("{other:?}"),
        }
        assert!(started.elapsed() >= ttl * 2);
        assert!(keeper.is_held());
    });
}

/// A renewal that reached the server but whose answer was lost leaves the holder with a
/// stale revision; its next renewal sees its own value (holder and token) and goes on,
/// rather than reporting a false loss. (The lost answer is simulated by writing that value
/// behind the lease's back.)
#[test]
fn a_renewal_whose_answer_was_lost_is_recognised_as_ours() {
    with_server(|server| async move {
        let ttl = Duration::from_secs(5);
        let nats = client(&server).await;
        let a = Leases::open(&nats, ttl).await.unwrap();
        let mut lease = a.acquire("p", "a").await.unwrap();
        let store = async_nats::jetstream::new(nats)
            .get_key_value(DEFAULT_BUCKET)
            .await
            .unwrap();
        let ours = format!(r#"{{"holder":"a","token":{}}}"#, lease.token());
        let landed = store.put("p", ours.into_bytes().into()).await.unwrap();
        lease.renew().await.unwrap();
        assert!(lease.revision() > landed);
        // The same value under another token is someone else's.
        let other = format!(r#"{{"holder":"a","token":{landed}}}"#);
        store.put("p", other.into_bytes().into()).await.unwrap();
        assert!(matches!(lease.renew().await, Err(LeaseError::Lost { .. })));
    });
}
