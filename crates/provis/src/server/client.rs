//! A minimal client of the session protocol over a real WebSocket (tokio-tungstenite), for
//! the integration tests and `provis bench session`. It speaks raw JSON so tests can
//! also send what a correct client never would.

use std::time::Duration;

use anyhow::{anyhow, bail, Context};
use futures_util::{SinkExt, StreamExt};
use serde_json::Value;
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

/// One WebSocket connection to `ws://ADDR/ws`.
pub struct WsClient {
    socket: WebSocketStream<MaybeTlsStream<TcpStream>>,
}

impl WsClient {
    /// Connects to `ws://{addr}/ws`.
    pub async fn connect(addr: std::net::SocketAddr) -> anyhow::Result<WsClient> {
        let (socket, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/ws"))
            .await
            .with_context(|| format!("cannot connect to ws://{addr}/ws"))?;
        Ok(WsClient { socket })
    }

    /// Connects to `ws://{addr}/ws` with extra request headers (`Cookie`,
    /// `Authorization`, `Origin`, …).
    pub async fn connect_with(
        addr: std::net::SocketAddr,
        headers: &[(&str, &str)],
    ) -> anyhow::Result<WsClient> {
        WsClient::connect_url(&format!("ws://{addr}/ws"), headers).await
    }

    /// Connects to a WebSocket URL (such as `ws://ADDR/p/NAME/ws`, a project of a server
    /// of several) with extra request headers.
    pub async fn connect_url(url: &str, headers: &[(&str, &str)]) -> anyhow::Result<WsClient> {
        use tokio_tungstenite::tungstenite::client::IntoClientRequest;
        use tokio_tungstenite::tungstenite::http::{HeaderName, HeaderValue};
        let mut request = url.into_client_request()?;
        for (name, value) in headers {
            request.headers_mut().insert(
                HeaderName::from_bytes(name.as_bytes())?,
                HeaderValue::from_str(value)?,
            );
        }
        let (socket, _) = tokio_tungstenite::connect_async(request)
            .await
            .with_context(|| format!("cannot connect to {url}"))?;
        Ok(WsClient { socket })
    }

    /// Connects to a WebSocket URL and joins with a credential: returns the `welcome`.
    pub async fn join_url(
        url: &str,
        name: &str,
        role: &str,
        token: &str,
    ) -> anyhow::Result<(WsClient, Value)> {
        let mut c = WsClient::connect_url(url, &[]).await?;
        c.send_json(&serde_json::json!({"type": "hello", "v": 1, "name": name, "role": role, "token": token}))
            .await?;
        let welcome = c.recv_type("welcome", Duration::from_secs(30)).await?;
        Ok((c, welcome))
    }

    /// Connects and joins with a credential (`token` in `hello`): returns the `welcome`.
    pub async fn join_with_token(
        addr: std::net::SocketAddr,
        name: &str,
        role: &str,
        token: &str,
    ) -> anyhow::Result<(WsClient, Value)> {
        let mut c = WsClient::connect(addr).await?;
        c.send_json(&serde_json::json!({"type": "hello", "v": 1, "name": name, "role": role, "token": token}))
            .await?;
        let welcome = c.recv_type("welcome", Duration::from_secs(10)).await?;
        Ok((c, welcome))
    }

    /// Connects and joins: sends `hello` and returns the `welcome`.
    pub async fn join(
        addr: std::net::SocketAddr,
        name: &str,
        role: &str,
    ) -> anyhow::Result<(WsClient, Value)> {
        let mut c = WsClient::connect(addr).await?;
        c.send_json(&serde_json::json!({"type": "hello", "v": 1, "name": name, "role": role}))
            .await?;
        let welcome = c.recv_type("welcome", Duration::from_secs(10)).await?;
        Ok((c, welcome))
    }

    /// Sends a text frame.
    pub async fn send_text(&mut self, text: impl Into<String>) -> anyhow::Result<()> {
        let text: String = text.into();
        self.socket.send(Message::Text(text.into())).await?;
        Ok(())
    }

    /// Sends a binary frame.
    pub async fn send_binary(&mut self, bytes: Vec<u8>) -> anyhow::Result<()> {
        self.socket.send(Message::Binary(bytes.into())).await?;
        Ok(())
    }

    /// Sends a JSON value as a text frame.
    pub async fn send_json(&mut self, value: &Value) -> anyhow::Result<()> {
        self.send_text(value.to_string()).await
    }

    /// Sends an order with correlation number `id`.
    pub async fn order(&mut self, id: u64, order: Value) -> anyhow::Result<()> {
        self.send_json(&serde_json::json!({"type": "order", "id": id, "order": order}))
            .await
    }

    /// The next server message, within `timeout`. Errors on close or timeout.
    pub async fn recv(&mut self, timeout: Duration) -> anyhow::Result<Value> {
        loop {
            let frame = tokio::time::timeout(timeout, self.socket.next())
                .await
                .map_err(|_| anyhow!("no message within {timeout:?}"))?;
            match frame {
                Some(Ok(Message::Text(t))) => {
                    return serde_json::from_str(t.as_str()).context("server sent non-JSON")
                }
                Some(Ok(Message::Close(_))) | None => bail!("the server closed the connection"),
                Some(Ok(_)) => continue,
                Some(Err(e)) => return Err(e.into()),
            }
        }
    }

    /// Skips messages until one satisfies `want`, within `timeout` overall.
    pub async fn recv_until(
        &mut self,
        timeout: Duration,
        mut want: impl FnMut(&Value) -> bool,
    ) -> anyhow::Result<Value> {
        let deadline = tokio::time::Instant::now() + timeout;
        // What was skipped, for the error (a test that times out says what it saw).
        let mut skipped: Vec<String> = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            let m = match self.recv(left).await {
                Ok(m) => m,
                Err(e) => {
                    let n = skipped.len();
                    let tail = skipped[n.saturating_sub(8)..].join(", ");
                    return Err(e.context(format!(
                        "waiting {timeout:?} for a message; skipped {n}, the last: [{tail}]"
                    )));
                }
            };
            if want(&m) {
                return Ok(m);
            }
            let kind = m["type"].as_str().unwrap_or("?");
            skipped.push(
                match (m["event"]["body"]["type"].as_str(), m["code"].as_str()) {
                    (Some(body), _) => format!("{kind}/{body}"),
                    (None, Some(code)) => {
                        format!("{kind} {code}: {}", m["reason"].as_str().unwrap_or(""))
                    }
                    (None, None) => kind.to_string(),
                },
            );
        }
    }

    /// Skips messages until one of type `kind`.
    pub async fn recv_type(&mut self, kind: &str, timeout: Duration) -> anyhow::Result<Value> {
        self.recv_until(timeout, |m| m["type"] == kind).await
    }

    /// True if the server closes the connection (or it ends) within `timeout`; messages
    /// before the close are skipped.
    pub async fn closed_within(&mut self, timeout: Duration) -> bool {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            match tokio::time::timeout(left, self.socket.next()).await {
                Err(_) => return false,
                Ok(Some(Ok(Message::Close(_)))) | Ok(None) | Ok(Some(Err(_))) => return true,
                Ok(Some(Ok(_))) => continue,
            }
        }
    }

    /// Reads and discards everything until the connection ends (for idle clients).
    pub async fn drain(mut self) {
        while let Some(Ok(_)) = self.socket.next().await {}
    }
}
