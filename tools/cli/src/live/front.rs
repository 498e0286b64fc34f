//! The live server's front door: every Foxglove-protocol client, whatever name it asks for.
//!
//! Foxglove Studio 1.x, Lichtblick (its open-source continuation) and the npm client
//! `@foxglove/ws-protocol` ask for the WebSocket subprotocol `foxglove.websocket.v1`; the
//! `foxglove` SDK's server (0.30, which has no setting for it) accepts only its own names,
//! `foxglove.sdk.v1` and `foxglove.sdk.v1.1`, for the same protocol. A [`Front`] listens where
//! the user asked, hands each connection to the SDK's server on a loopback port of its own,
//! and renames the subprotocol in the upgrade request (`foxglove.websocket.v1` →
//! `foxglove.sdk.v1`, the protocol with inline schemas that the old name stands for) and back
//! in the answer. Nothing after the handshake is read or changed: the bytes are copied as
//! they come, both ways.
//!
//! Every wait is bounded: a client has [`HEAD_TIMEOUT`] to send its upgrade request (at most
//! [`HEAD_LIMIT`] bytes), and at most [`MAX_CONNECTIONS`] are relayed at once; more are
//! closed at once. A garbage request is closed without reaching the SDK's server.

use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// The subprotocol Studio 1.x, Lichtblick and `@foxglove/ws-protocol` ask for.
pub const LEGACY_SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// The SDK's name for the same protocol (inline schemas).
pub const SDK_SUBPROTOCOL: &str = "foxglove.sdk.v1";
/// How long a client may take to send its upgrade request.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(5);
/// The largest upgrade request or answer read.
pub const HEAD_LIMIT: usize = 16 * 1024;
/// Connections relayed at once (viewers; a flood beyond this is closed at once).
pub const MAX_CONNECTIONS: usize = 64;

/// The accepting thread and what stops it.
pub struct Front {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    accept: Option<JoinHandle<()>>,
}

impl Front {
    /// Relays connections to `listener` on to `backend` (the SDK's server).
    pub fn start(listener: TcpListener, backend: SocketAddr) -> io::Result<Front> {
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let open = Arc::new(AtomicUsize::new(0));
        let flag = stop.clone();
        let accept = std::thread::Builder::new()
            .name("live-front".into())
            .spawn(move || {
                for conn in listener.incoming() {
                    if flag.load(Ordering::Relaxed) {
                        break;
                    }
                    let Ok(client) = conn else { continue };
                    if open.fetch_add(1, Ordering::AcqRel) >= MAX_CONNECTIONS {
                        open.fetch_sub(1, Ordering::AcqRel);
                        let _ = client.shutdown(Shutdown::Both);
                        continue;
                    }
                    let held = open.clone();
                    let spawned =
                        std::thread::Builder::new()
                            .name("live-relay".into())
                            .spawn(move || {
                                let _ = relay(client, backend);
                                held.fetch_sub(1, Ordering::AcqRel);
                            });
                    if spawned.is_err() {
                        open.fetch_sub(1, Ordering::AcqRel);
                    }
                }
            })?;
        Ok(Front {
            addr,
            stop,
            accept: Some(accept),
        })
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stops accepting (relayed connections end when the SDK's server closes them).
    pub fn stop(mut self) {
        self.shut();
    }

    fn shut(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Wake the blocking accept with a connection of our own.
        let wake = match self.addr.ip() {
            ip if ip.is_unspecified() => SocketAddr::new(
                if ip.is_ipv4() {
                    std::net::Ipv4Addr::LOCALHOST.into()
                } else {
                    std::net::Ipv6Addr::LOCALHOST.into()
                },
                self.addr.port(),
            ),
            _ => self.addr,
        };
        let _ = TcpStream::connect_timeout(&wake, Duration::from_secs(1));
        if let Some(h) = self.accept.take() {
            let _ = h.join();
        }
    }
}

impl Drop for Front {
    fn drop(&mut self) {
        if self.accept.is_some() {
            self.shut();
        }
    }
}

/// Reads an HTTP head (up to and with the blank line) from `from`; what came after it stays
/// in the returned buffer's tail: (head length, bytes read).
fn read_head(from: &mut TcpStream) -> io::Result<(usize, Vec<u8>)> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        let n = from.read(&mut chunk)?;
        if n == 0 {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "closed before the end of its head",
            ));
        }
        buf.extend_from_slice(&chunk[..n]);
        if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            return Ok((end + 4, buf));
        }
        if buf.len() > HEAD_LIMIT {
            return Err(io::Error::new(io::ErrorKind::InvalidData, "head too long"));
        }
    }
}

/// `head` with the value of its `Sec-WebSocket-Protocol` header lines passed through `map`
/// (a line `map` returns `None` for stays as it is); whether any line changed.
fn rewrite_protocol(head: &str, map: impl Fn(&str) -> Option<String>) -> (String, bool) {
    let mut out = String::with_capacity(head.len() + 8);
    let mut changed = false;
    for line in head.split_inclusive("\r\n") {
        let (name, value) = match line.split_once(':') {
            Some((n, v)) if n.trim().eq_ignore_ascii_case("sec-websocket-protocol") => (n, v),
            _ => {
                out.push_str(line);
                continue;
            }
        };
        match map(value.trim()) {
            Some(new) => {
                out.push_str(name);
                out.push_str(": ");
                out.push_str(&new);
                out.push_str("\r\n");
                changed = true;
            }
            None => out.push_str(line),
        }
    }
    (out, changed)
}

/// What a client's offer of subprotocols becomes for the SDK's server: unchanged when it
/// offers one of the SDK's names, the SDK's name for the protocol when it offers only the
/// old one.
fn offer_for_sdk(offer: &str) -> Option<String> {
    let names: Vec<&str> = offer.split(',').map(str::trim).collect();
    let sdk = names.iter().any(|n| n.starts_with("foxglove.sdk."));
    (!sdk && names.contains(&LEGACY_SUBPROTOCOL)).then(|| SDK_SUBPROTOCOL.to_string())
}

/// Relays one connection: the upgrade request (renamed where needed), the SDK's answer
/// (renamed back), then every byte both ways until either side closes.
fn relay(mut client: TcpStream, backend: SocketAddr) -> io::Result<()> {
    client.set_read_timeout(Some(HEAD_TIMEOUT))?;
    let (len, request) = read_head(&mut client)?;
    let head = std::str::from_utf8(&request[..len])
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidData, "a head not in UTF-8"))?;
    let (head, renamed) = rewrite_protocol(head, offer_for_sdk);
    let mut server = TcpStream::connect_timeout(&backend, HEAD_TIMEOUT)?;
    server.set_nodelay(true)?;
    client.set_nodelay(true)?;
    server.write_all(head.as_bytes())?;
    server.write_all(&request[len..])?;
    if renamed {
        server.set_read_timeout(Some(HEAD_TIMEOUT))?;
        let (len, answer) = read_head(&mut server)?;
        let head = String::from_utf8_lossy(&answer[..len]);
        let (head, _) = rewrite_protocol(&head, |v| {
            (v == SDK_SUBPROTOCOL).then(|| LEGACY_SUBPROTOCOL.to_string())
        });
        client.write_all(head.as_bytes())?;
        client.write_all(&answer[len..])?;
        server.set_read_timeout(None)?;
    }
    client.set_read_timeout(None)?;
    let (mut client_in, mut server_out) = (client.try_clone()?, server.try_clone()?);
    let upstream = std::thread::Builder::new()
        .name("live-relay-up".into())
        .spawn(move || {
            let _ = io::copy(&mut client_in, &mut server_out);
            let _ = server_out.shutdown(Shutdown::Write);
        })?;
    let _ = io::copy(&mut server, &mut client);
    let _ = client.shutdown(Shutdown::Both);
    let _ = server.shutdown(Shutdown::Both);
    let _ = upstream.join();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_an_offer_without_an_sdk_name_is_renamed() {
        assert_eq!(
            offer_for_sdk("foxglove.websocket.v1").as_deref(),
            Some(SDK_SUBPROTOCOL)
        );
        assert_eq!(offer_for_sdk("foxglove.sdk.v1"), None);
        assert_eq!(
            offer_for_sdk("foxglove.sdk.v1.1, foxglove.websocket.v1"),
            None
        );
        assert_eq!(offer_for_sdk("chat"), None);
    }

    #[test]
    fn the_header_is_rewritten_whatever_its_case_and_the_rest_kept() {
        let head =
            "GET / HTTP/1.1\r\nHost: x\r\nsec-websocket-protocol: foxglove.websocket.v1\r\n\r\n";
        let (out, changed) = rewrite_protocol(head, offer_for_sdk);
        assert!(changed);
        assert_eq!(
            out,
            "GET / HTTP/1.1\r\nHost: x\r\nsec-websocket-protocol: foxglove.sdk.v1\r\n\r\n"
        );
        let (same, changed) = rewrite_protocol("GET / HTTP/1.1\r\nHost: x\r\n\r\n", offer_for_sdk);
        assert!(!changed);
        assert_eq!(same, "GET / HTTP/1.1\r\nHost: x\r\n\r\n");
    }

    #[test]
    fn a_silent_or_garbage_client_is_closed_within_its_time() {
        let backend = TcpListener::bind("127.0.0.1:0").unwrap();
        let front = Front::start(
            TcpListener::bind("127.0.0.1:0").unwrap(),
            backend.local_addr().unwrap(),
        )
        .unwrap();
        let mut garbage = TcpStream::connect(front.addr()).unwrap();
        garbage.write_all(&[0xff; HEAD_LIMIT + 2048]).unwrap();
        garbage
            .set_read_timeout(Some(HEAD_TIMEOUT + Duration::from_secs(5)))
            .unwrap();
        let mut buf = [0u8; 16];
        // Closed (EOF or reset) without an answer, and nothing reached the backend.
        assert!(matches!(garbage.read(&mut buf), Ok(0) | Err(_)));
        backend.set_nonblocking(true).unwrap();
        assert!(
            backend.accept().is_err(),
            "garbage reached the SDK's server"
        );
        front.stop();
    }
}
