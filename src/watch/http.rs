//! A small HTTP/1.1 server on `std::net` for `showc watch`: GET and HEAD
//! only, one thread a connection, one response a connection
//! (`Connection: close`), nothing cached. It serves what a [`Handler`]
//! answers; the handler decides which paths exist ([`file_name`] maps a
//! request to a file of the output folder and refuses anything else).
//!
//! Requests are read with a deadline and a size cap, so that a client that
//! sends nothing, or too much, holds one thread for a few seconds at most;
//! at most [`MAX_CONNECTIONS`] are served at once (the rest get 503).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

/// The most connections served at once (a page holds one for its events).
pub const MAX_CONNECTIONS: usize = 64;

/// The longest request head read (request line and headers), bytes.
const MAX_HEAD: usize = 16 * 1024;

/// How long a client may take to send its request.
const READ_TIMEOUT: Duration = Duration::from_secs(5);

/// A request, as far as a GET-only server needs it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// `GET` or `HEAD`.
    pub method: String,
    /// The path, percent-decoded, without the query (`/`, `/report.html`).
    /// `None` when it does not decode (a broken escape, not UTF-8, a NUL).
    pub path: Option<String>,
}

/// What a handler answers.
pub enum Reply {
    /// A whole body.
    Body {
        /// The status code (200, 404, …).
        status: u16,
        /// The `Content-Type`.
        content_type: &'static str,
        /// The bytes.
        body: Vec<u8>,
    },
    /// A stream of server-sent events (`text/event-stream`): the function
    /// writes events until the client goes or it returns.
    Events(Stream),
}

/// What writes an event stream: until the client goes, or it returns.
pub type Stream = Box<dyn FnOnce(&mut dyn Write) + Send>;

impl Reply {
    /// A plain-text answer with `status`.
    #[must_use]
    pub fn text(status: u16, text: &str) -> Reply {
        Reply::Body { status, content_type: "text/plain; charset=utf-8", body: text.as_bytes().to_vec() }
    }
}

/// Answers requests; called from the connection's thread.
pub type Handler = Arc<dyn Fn(&Request) -> Reply + Send + Sync>;

/// The reason phrase of a status code.
fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        204 => "No Content",
        400 => "Bad Request",
        404 => "Not Found",
        405 => "Method Not Allowed",
        414 => "URI Too Long",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Internal Server Error",
    }
}

/// The content type of a file by its extension (`application/octet-stream`
/// for what is not listed).
#[must_use]
pub fn content_type(name: &str) -> &'static str {
    let ext = name.rsplit_once('.').map(|(_, e)| e.to_ascii_lowercase()).unwrap_or_default();
    match ext.as_str() {
        "html" => "text/html; charset=utf-8",
        "json" => "application/json",
        "csv" => "text/csv; charset=utf-8",
        "ron" | "txt" => "text/plain; charset=utf-8",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "js" => "text/javascript; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "zip" => "application/zip",
        _ => "application/octet-stream",
    }
}

/// Decodes `%XX` escapes; `None` for a broken escape, bytes that are not
/// UTF-8, or a NUL.
#[must_use]
pub fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    let text = String::from_utf8(out).ok()?;
    (!text.contains('\0')).then_some(text)
}

/// The file of the served folder a path names: one plain name
/// (`/report.html` → `report.html`). Anything else is `None`, which the
/// server answers with 404: a path with another `/` (a subfolder, `//`), a
/// `\`, a name starting with `.` (`..`, a hidden or temporary file), or
/// one with a character outside `A-Z a-z 0-9 . _ -`. So no request
/// reaches outside the folder, however it is escaped (the path is
/// decoded first, once).
#[must_use]
pub fn file_name(path: &str) -> Option<&str> {
    let name = path.strip_prefix('/')?;
    let plain = !name.is_empty()
        && !name.starts_with('.')
        && name.bytes().all(|c| c.is_ascii_alphanumeric() || matches!(c, b'.' | b'_' | b'-'));
    plain.then_some(name)
}

/// Parses a request head (the request line and the headers, up to the
/// blank line); `Err` is the status to answer.
fn parse_head(head: &str) -> Result<Request, u16> {
    let line = head.lines().next().ok_or(400u16)?;
    let mut parts = line.split(' ');
    let (Some(method), Some(target), Some(version), None) = (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(400);
    };
    if !version.starts_with("HTTP/1.") {
        return Err(400);
    }
    if method != "GET" && method != "HEAD" {
        return Err(405);
    }
    // An absolute URL (`http://host/x`) is allowed by HTTP/1.1; its path is
    // what counts.
    let target = match target.strip_prefix("http://") {
        Some(rest) => rest.find('/').map_or("/", |i| &rest[i..]),
        None => target,
    };
    if !target.starts_with('/') {
        return Err(400);
    }
    let raw = target.split(['?', '#']).next().unwrap_or("/");
    Ok(Request { method: method.to_string(), path: percent_decode(raw) })
}

/// Reads a request head from `r`, at most [`MAX_HEAD`] bytes.
fn read_head(r: &mut impl BufRead) -> Result<String, u16> {
    let mut head = Vec::new();
    loop {
        let mut line = Vec::new();
        let n = r
            .take((MAX_HEAD - head.len().min(MAX_HEAD)) as u64 + 1)
            .read_until(b'\n', &mut line)
            .map_err(|_| 400u16)?;
        if n == 0 {
            return Err(400);
        }
        head.extend_from_slice(&line);
        if head.len() > MAX_HEAD {
            return Err(431);
        }
        if line == b"\r\n" || line == b"\n" {
            break;
        }
    }
    String::from_utf8(head).map_err(|_| 400)
}

/// Writes a whole response; HEAD gets the headers alone.
fn write_body(
    w: &mut impl Write,
    head_only: bool,
    status: u16,
    content_type: &str,
    body: &[u8],
) -> std::io::Result<()> {
    let mut out = format!(
        "HTTP/1.1 {status} {}\r\nContent-Type: {content_type}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n",
        reason(status)
    );
    // A 204 has no body, and says no length.
    if status != 204 {
        out.push_str(&format!("Content-Length: {}\r\n", body.len()));
    }
    if status == 405 {
        out.push_str("Allow: GET, HEAD\r\n");
    }
    out.push_str("\r\n");
    let mut bytes = out.into_bytes();
    if !head_only {
        bytes.extend_from_slice(body);
    }
    w.write_all(&bytes)?;
    w.flush()
}

/// Serves one connection.
fn serve_one(stream: TcpStream, handler: &Handler) {
    let _ = stream.set_read_timeout(Some(READ_TIMEOUT));
    let _ = stream.set_nodelay(true);
    let Ok(read_half) = stream.try_clone() else { return };
    let mut reader = BufReader::new(read_half);
    let mut w = stream;
    let req = match read_head(&mut reader).and_then(|h| parse_head(&h)) {
        Ok(r) => r,
        Err(status) => {
            let _ = write_body(&mut w, false, status, "text/plain; charset=utf-8", reason(status).as_bytes());
            return;
        }
    };
    let head_only = req.method == "HEAD";
    match handler(&req) {
        Reply::Body { status, content_type, body } => {
            let _ = write_body(&mut w, head_only, status, content_type, &body);
        }
        Reply::Events(stream) => {
            let head = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n";
            if w.write_all(head.as_bytes()).and_then(|()| w.flush()).is_err() || head_only {
                return;
            }
            stream(&mut w);
        }
    }
}

/// Serves `listener` on a thread of its own with `handler`, until the
/// process ends. Returns at once.
pub fn serve(listener: TcpListener, handler: Handler) {
    let open = Arc::new(AtomicUsize::new(0));
    let spawned = std::thread::Builder::new().name("showc-http".into()).spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { continue };
            if open.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
                open.fetch_sub(1, Ordering::SeqCst);
                let _ = write_body(&mut stream, false, 503, "text/plain; charset=utf-8", b"too many connections");
                continue;
            }
            let (h, o) = (handler.clone(), open.clone());
            let worker = std::thread::Builder::new().name("showc-http-conn".into()).spawn(move || {
                serve_one(stream, &h);
                o.fetch_sub(1, Ordering::SeqCst);
            });
            if worker.is_err() {
                open.fetch_sub(1, Ordering::SeqCst);
            }
        }
    });
    // Without a thread nothing is served; the watch goes on building.
    drop(spawned);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_line_gives_its_method_and_decoded_path() {
        let r = parse_head("GET /a%20b.html?x=1 HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        assert_eq!(r, Request { method: "GET".into(), path: Some("/a b.html".into()) });
        let r = parse_head("HEAD http://127.0.0.1:8/report.json HTTP/1.0\r\n\r\n").unwrap();
        assert_eq!(r.path.as_deref(), Some("/report.json"));
        assert_eq!(parse_head("POST / HTTP/1.1\r\n\r\n"), Err(405));
        assert_eq!(parse_head("GET / SPDY\r\n\r\n"), Err(400));
        assert_eq!(parse_head("GET  / HTTP/1.1\r\n\r\n"), Err(400));
        assert_eq!(parse_head("GET x HTTP/1.1\r\n\r\n"), Err(400));
        assert_eq!(parse_head("GET /%zz HTTP/1.1\r\n\r\n").unwrap().path, None);
        assert_eq!(parse_head("GET /a%00 HTTP/1.1\r\n\r\n").unwrap().path, None);
    }

    #[test]
    fn only_a_plain_name_in_the_folder_is_a_file() {
        assert_eq!(file_name("/report.html"), Some("report.html"));
        assert_eq!(file_name("/show.skyc"), Some("show.skyc"));
        for bad in [
            "/",
            "/..",
            "/../etc/passwd",
            "/a/../../b",
            "//etc/passwd",
            "/sub/x.html",
            "/.hidden",
            "/.out.showc-tmp-1",
            "/a\\..\\b",
            "/a b",
            "relative",
        ] {
            assert_eq!(file_name(bad), None, "{bad}");
        }
        // Decoded first, once: an escaped `..` or `/` is refused as the
        // character it stands for.
        for escaped in ["/%2e%2e/secret", "/..%2fsecret", "/%2F%2Fetc", "/%5c..%5csecret"] {
            let path = percent_decode(escaped).unwrap();
            assert_eq!(file_name(&path), None, "{escaped}");
        }
    }

    #[test]
    fn heads_too_long_or_cut_short_are_refused() {
        let long = format!("GET /{} HTTP/1.1\r\n\r\n", "a".repeat(MAX_HEAD));
        assert_eq!(read_head(&mut long.as_bytes()), Err(431));
        assert_eq!(read_head(&mut "GET / HTTP/1.1\r\nHost".as_bytes()), Err(400));
        assert!(read_head(&mut "GET / HTTP/1.1\r\n\r\nrest".as_bytes()).is_ok());
    }

    #[test]
    fn content_types_by_extension() {
        assert_eq!(content_type("preview.html"), "text/html; charset=utf-8");
        assert_eq!(content_type("report.JSON"), "application/json");
        assert_eq!(content_type("trajectories.csv"), "text/csv; charset=utf-8");
        assert_eq!(content_type("show.skyc"), "application/octet-stream");
        assert_eq!(content_type("skybrush-csv.zip"), "application/zip");
        assert_eq!(content_type("noext"), "application/octet-stream");
    }

    #[test]
    fn a_served_handler_answers_over_tcp_and_unknown_methods_get_405() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        serve(
            listener,
            Arc::new(|r: &Request| match r.path.as_deref() {
                Some("/hi") => Reply::text(200, "hello"),
                _ => Reply::text(404, "no"),
            }),
        );
        let ask = |text: &str| {
            let mut s = TcpStream::connect(addr).unwrap();
            s.write_all(text.as_bytes()).unwrap();
            let mut out = String::new();
            s.read_to_string(&mut out).unwrap();
            out
        };
        let ok = ask("GET /hi HTTP/1.1\r\nHost: x\r\n\r\n");
        assert!(ok.starts_with("HTTP/1.1 200 OK\r\n"), "{ok}");
        assert!(ok.contains("Content-Length: 5\r\n") && ok.ends_with("\r\n\r\nhello"), "{ok}");
        let head = ask("HEAD /hi HTTP/1.1\r\n\r\n");
        assert!(head.starts_with("HTTP/1.1 200 OK") && head.ends_with("\r\n\r\n"), "{head}");
        assert!(ask("GET /nope HTTP/1.1\r\n\r\n").starts_with("HTTP/1.1 404 Not Found"));
        let post = ask("DELETE /hi HTTP/1.1\r\n\r\n");
        assert!(post.starts_with("HTTP/1.1 405") && post.contains("Allow: GET, HEAD"), "{post}");
    }
}
