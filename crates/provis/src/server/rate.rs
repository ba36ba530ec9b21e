//! Per-connection rate limits: token buckets (a bucket holds up to `burst` tokens, refilled
//! at `per_second`; a message takes one or is refused with `rate-limited`). A drag sends
//! moves at 10 Hz and camera poses alongside; a client sending thousands a second holds
//! the session lock for everyone else, and a chat flood reaches every user.

use std::time::Instant;

/// One token bucket.
#[derive(Clone, Debug)]
pub struct TokenBucket {
    burst: f64,
    per_second: f64,
    tokens: f64,
    last: Instant,
}

impl TokenBucket {
    /// A full bucket of `burst` tokens refilled at `per_second`.
    pub fn new(burst: f64, per_second: f64, now: Instant) -> TokenBucket {
        TokenBucket {
            burst,
            per_second,
            tokens: burst,
            last: now,
        }
    }

    /// Takes a token at `now`, if there is one.
    pub fn admit(&mut self, now: Instant) -> bool {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = self.last.max(now);
        self.tokens = (self.tokens + dt * self.per_second).min(self.burst);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// Every message of a connection (burst 200, 100 a second): far above a drag at 10 Hz with
/// its camera poses.
pub const MESSAGES: (f64, f64) = (200.0, 100.0);

/// Chat lines of a connection (burst 10, 1 a second).
pub const CHAT: (f64, f64) = (10.0, 1.0);

/// The limits of one connection.
#[derive(Clone, Debug)]
pub struct Limits {
    /// Every message.
    pub messages: TokenBucket,
    /// Chat lines (also counted as messages).
    pub chat: TokenBucket,
}

impl Limits {
    /// Full buckets at `now`.
    pub fn new(now: Instant) -> Limits {
        Limits {
            messages: TokenBucket::new(MESSAGES.0, MESSAGES.1, now),
            chat: TokenBucket::new(CHAT.0, CHAT.1, now),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_bucket_admits_its_burst_then_its_rate() {
        let t0 = Instant::now();
        let mut b = TokenBucket::new(10.0, 2.0, t0);
        assert_eq!((0..100).filter(|_| b.admit(t0)).count(), 10);
        assert!(!b.admit(t0 + Duration::from_millis(400)));
        assert!(b.admit(t0 + Duration::from_millis(500)));
        // A long pause refills to the burst, no more.
        let later = t0 + Duration::from_secs(60);
        assert_eq!((0..100).filter(|_| b.admit(later)).count(), 10);
        // Time going backwards (it does not with Instant, but cheaply guarded).
        assert!(!b.admit(t0));
    }
}
