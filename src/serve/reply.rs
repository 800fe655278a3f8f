//! A reply to one request, before it goes on the wire: status, content type and body.
//! Every route returns one (errors included: a 400 or 404 is an HTML page saying
//! what was wrong), so the routes are tested without a socket.

use super::pages;

/// One HTTP reply.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// HTTP status code.
    pub status: u16,
    /// `Content-Type` header.
    pub content_type: &'static str,
    /// The body.
    pub body: Vec<u8>,
}

impl Reply {
    /// A 200 HTML page.
    pub fn html(body: String) -> Reply {
        Reply {
            status: 200,
            content_type: "text/html; charset=utf-8",
            body: body.into_bytes(),
        }
    }

    /// A 200 JSON document.
    pub fn json(value: &serde_json::Value) -> Reply {
        Reply {
            status: 200,
            content_type: "application/json",
            body: value.to_string().into_bytes(),
        }
    }

    /// A 200 SVG picture.
    pub fn svg(body: String) -> Reply {
        Reply {
            status: 200,
            content_type: "image/svg+xml",
            body: body.into_bytes(),
        }
    }

    /// A 200 static asset.
    pub fn asset(content_type: &'static str, body: &'static str) -> Reply {
        Reply {
            status: 200,
            content_type,
            body: body.as_bytes().to_vec(),
        }
    }

    /// An error page: `status` with `message` (one line saying what was wrong). A
    /// request for JSON (`json`) gets `{"error": message}` instead of HTML.
    pub fn error(status: u16, message: &str, json: bool) -> Reply {
        if json {
            Reply {
                status,
                content_type: "application/json",
                body: serde_json::json!({ "error": message })
                    .to_string()
                    .into_bytes(),
            }
        } else {
            Reply {
                status,
                content_type: "text/html; charset=utf-8",
                body: pages::error_page(status, message).into_bytes(),
            }
        }
    }
}
