//! One entity's receiving side: its subscriptions (one per sensed kind, one for its own
//! subject), merged back into per-sender order, decoded and filtered into its [`Inbox`].
//!
//! The NATS server delivers one publisher connection's messages to one subscriber
//! connection in publication order, whatever their subjects; the client pushes them, in
//! that order, into one channel per subscription. Two subscriptions can therefore hold
//! one sender's envelopes in an order a plain `select` would mix up. The merge takes, at
//! every wake-up, everything waiting in *all* the entity's subscriptions — pass after
//! pass until a whole pass finds nothing — and delivers that batch sorted by
//! `(sender, sequence)`. Anything that reached a channel before the final, empty pass began
//! is in the batch, and a message pushed later was published later than everything its
//! sender has in the batch, so each sender's envelopes come out in sequence order.
//!
//! [`Inbox`]: crate::Inbox

use std::pin::Pin;
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::task::{Context, Poll};

use async_nats::Subscriber;
use futures_util::Stream;
use tokio::sync::oneshot;

use super::subject;
use super::Counters;
use crate::envelope::{EntityId, Envelope};
use crate::sensor::Sensors;
use crate::stimulus::{Payload, StimulusKind};

/// Who receives: the entity's id, its sensors, and its project's broadcast subjects.
pub(crate) struct Receiver {
    id: EntityId,
    sensors: Sensors,
    /// The broadcast subject of each kind, in [`StimulusKind::ALL`] order.
    broadcasts: Vec<String>,
}

impl Receiver {
    pub(crate) fn new(id: EntityId, sensors: Sensors, project: &str) -> Receiver {
        Receiver {
            id,
            sensors,
            broadcasts: StimulusKind::ALL
                .iter()
                .map(|&kind| subject::broadcast(project, kind))
                .collect(),
        }
    }

    /// True when the entity perceives this envelope, which came in on `subject`: its own
    /// subject's envelopes addressed to it, or broadcasts on their kind's subject, except
    /// its own; in both cases only kinds its sensors accept.
    fn perceives<P: Payload>(&self, subject: &str, envelope: &Envelope<P>) -> bool {
        let kind = envelope.stimulus.kind();
        if !self.sensors.accepts(kind) {
            return false;
        }
        match envelope.to {
            Some(to) => to == self.id,
            None => {
                envelope.from != self.id
                    && self.broadcasts.get(kind as usize).map(String::as_str) == Some(subject)
            }
        }
    }
}

/// Everything waiting in the subscriptions (see the module docs), or `None` once all have
/// ended (the client closed).
fn poll_batch(
    subscriptions: &mut Vec<Subscriber>,
    cx: &mut Context<'_>,
) -> Poll<Option<Vec<async_nats::Message>>> {
    let mut batch = Vec::new();
    loop {
        let mut got = false;
        let mut i = 0;
        while i < subscriptions.len() {
            match Pin::new(&mut subscriptions[i]).poll_next(cx) {
                Poll::Ready(Some(message)) => {
                    batch.push(message);
                    got = true;
                }
                Poll::Ready(None) => {
                    subscriptions.swap_remove(i);
                }
                Poll::Pending => i += 1,
            }
        }
        if !got {
            break;
        }
    }
    if !batch.is_empty() {
        Poll::Ready(Some(batch))
    } else if subscriptions.is_empty() {
        Poll::Ready(None)
    } else {
        Poll::Pending
    }
}

/// Runs until `stop` fires (detach) or is dropped (the transport is dropped), the inbox
/// is dropped, or the client closes; then unsubscribes and drops the inbox's sender, so the
/// inbox closes once drained. A message that is not an envelope of `P` is counted and
/// dropped.
pub(crate) async fn run<P: Payload>(
    me: Receiver,
    mut subscriptions: Vec<Subscriber>,
    inbox: Sender<Arc<Envelope<P>>>,
    mut stop: oneshot::Receiver<()>,
    counters: Arc<Counters>,
) {
    'receiving: loop {
        let batch = tokio::select! {
            biased;
            _ = &mut stop => break,
            // Unconstrained: tokio's cooperative budget would make a channel that holds
            // messages answer `Pending` after a hundred or so polls, and an "empty" pass
            // would not be one.
            batch = tokio::task::unconstrained(std::future::poll_fn(|cx| {
                poll_batch(&mut subscriptions, cx)
            })) => batch,
        };
        let Some(batch) = batch else { break };
        let mut envelopes = Vec::with_capacity(batch.len());
        for message in batch {
            match serde_json::from_slice::<Envelope<P>>(&message.payload) {
                Ok(envelope) => {
                    if me.perceives(message.subject.as_str(), &envelope) {
                        envelopes.push(envelope);
                    }
                }
                Err(e) => {
                    counters
                        .malformed
                        .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    eprintln!(
                        "viper: nats: dropped a malformed envelope on {} ({} bytes): {e}",
                        message.subject,
                        message.payload.len()
                    );
                }
            }
        }
        envelopes.sort_by_key(|e| (e.from, e.sequence));
        for envelope in envelopes {
            if inbox.send(Arc::new(envelope)).is_err() {
                break 'receiving;
            }
            counters
                .delivered
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
    }
    for mut subscription in subscriptions {
        let _ = subscription.unsubscribe().await;
    }
}
