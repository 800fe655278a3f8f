//! The routes: a request's method and path parsed into a [`Route`] (or the 400, 404
//! or 405 reply that it gets instead), and each route answered from the store.
//!
//! | path                        | reply                                            |
//! |-----------------------------|--------------------------------------------------|
//! | `/`                         | the overview page                                |
//! | `/campaign/NAME`            | the campaign page                                |
//! | `/run/KEY`                  | the run page (KEY: a job key or a unique prefix) |
//! | `/run/KEY/crack.svg`        | the run's crack picture                          |
//! | `/api/overview`             | every campaign's progress (JSON)                 |
//! | `/api/campaign/NAME`        | one campaign's progress (JSON)                   |
//! | `/api/campaign/NAME/data`   | its plots' data, estimates and grid (JSON)       |
//! | `/api/run/KEY`              | everything stored of one job (JSON)              |
//! | `/static/app.js`, `/static/style.css` | the pages' script and style sheet      |
//!
//! Only `GET` and `HEAD` are served (405 for any other method): nothing here changes
//! the database. A query string is ignored.

use super::failure::{store_error, Failure};
use super::reply::Reply;
use super::sources::Sources;
use super::{assets, campaign, overview, run};

/// What a request asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Route {
    /// The overview page.
    Overview,
    /// Every campaign's progress, JSON.
    OverviewJson,
    /// A campaign's page.
    Campaign(String),
    /// A campaign's progress, JSON.
    CampaignJson(String),
    /// A campaign's plot data, estimates and grid, JSON.
    CampaignData(String),
    /// A run's page (a key or key prefix).
    Run(String),
    /// A run, JSON.
    RunJson(String),
    /// A run's crack picture, SVG.
    Crack(String),
    /// A static asset: its content type and text.
    Asset(&'static str, &'static str),
}

impl Route {
    /// Whether an error reply to this route should be JSON.
    pub fn wants_json(&self) -> bool {
        matches!(
            self,
            Route::OverviewJson
                | Route::CampaignJson(_)
                | Route::CampaignData(_)
                | Route::RunJson(_)
        )
    }
}

/// Whether `name` is a campaign name: 1-64 of `A-Z a-z 0-9 _ . -` (the spec's rule).
fn campaign_name(name: &str) -> Result<String, String> {
    let ok = (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'.' | b'-'));
    if ok {
        Ok(name.to_string())
    } else {
        Err(format!(
            "`{}` is not a campaign name (1-64 of A-Z a-z 0-9 _ . -)",
            shorten(name)
        ))
    }
}

/// Whether `key` is a job key or a prefix of one: 1-64 hex digits.
fn job_key(key: &str) -> Result<String, String> {
    if (1..=64).contains(&key.len()) && key.bytes().all(|b| b.is_ascii_hexdigit()) {
        Ok(key.to_ascii_lowercase())
    } else {
        Err(format!(
            "`{}` is not a job key or key prefix (1-64 hex digits)",
            shorten(key)
        ))
    }
}

/// `s` cut to 80 characters for a message.
fn shorten(s: &str) -> String {
    if s.chars().count() > 80 {
        s.chars().take(80).collect::<String>() + "..."
    } else {
        s.to_string()
    }
}

/// Decodes `%XX` escapes of a path segment; `None` if an escape is malformed or the
/// result is not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b.get(i + 1..i + 3)?;
            let hex = std::str::from_utf8(hex).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Parses a request: `method` and `url` (path and optional query) into a route, or
/// the reply it gets instead.
pub fn parse(method: &str, url: &str) -> Result<Route, Reply> {
    let path = url.split(['?', '#']).next().unwrap_or("");
    let json = path.starts_with("/api/");
    if method != "GET" && method != "HEAD" {
        return Err(Reply::error(
            405,
            &format!("{method} is not served: this server only reads (GET, HEAD)"),
            json,
        ));
    }
    let bad = |m: String| Reply::error(400, &m, json);
    let Some(path) = percent_decode(path) else {
        return Err(bad(format!("`{}`: malformed %-escape", shorten(path))));
    };
    let trimmed = if path.len() > 1 {
        path.strip_suffix('/').unwrap_or(&path)
    } else {
        &path
    };
    let parts: Vec<&str> = trimmed.split('/').skip(1).collect();
    let route = match parts.as_slice() {
        [""] => Route::Overview,
        ["api", "overview"] => Route::OverviewJson,
        ["campaign", name] => Route::Campaign(campaign_name(name).map_err(bad)?),
        ["api", "campaign", name] => Route::CampaignJson(campaign_name(name).map_err(bad)?),
        ["api", "campaign", name, "data"] => Route::CampaignData(campaign_name(name).map_err(bad)?),
        ["run", key] => Route::Run(job_key(key).map_err(bad)?),
        ["run", key, "crack.svg"] => Route::Crack(job_key(key).map_err(bad)?),
        ["api", "run", key] => Route::RunJson(job_key(key).map_err(bad)?),
        ["static", "app.js"] => Route::Asset("text/javascript; charset=utf-8", assets::APP_JS),
        ["static", "style.css"] => Route::Asset("text/css; charset=utf-8", assets::STYLE_CSS),
        ["campaign"] | ["api", "campaign"] => {
            return Err(bad("no campaign name after `/campaign/`".into()))
        }
        ["run"] | ["api", "run"] => return Err(bad("no job key after `/run/`".into())),
        _ => {
            return Err(Reply::error(
                404,
                &format!("`{}`: no such page", shorten(&path)),
                json,
            ))
        }
    };
    Ok(route)
}

/// Answers `route` from the databases `sources`.
pub fn respond(store: &Sources, route: &Route) -> Reply {
    let json = route.wants_json();
    let answer = match route {
        Route::Overview => Ok(overview::page()),
        Route::OverviewJson => overview::json(store)
            .map(|v| Reply::json(&v))
            .map_err(Failure::from),
        Route::Campaign(name) => campaign::page(store, name),
        Route::CampaignJson(name) => campaign::progress(store, name),
        Route::CampaignData(name) => campaign::data(store, name),
        Route::Run(key) => run::page(store, key),
        Route::RunJson(key) => run::json(store, key),
        Route::Crack(key) => run::crack(store, key),
        Route::Asset(kind, text) => Ok(Reply::asset(kind, text)),
    };
    match answer {
        Ok(r) => r,
        Err(Failure::Reply(r)) => r,
        Err(Failure::Store(e)) => store_error(&e, json),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(method: &str, url: &str) -> u16 {
        match parse(method, url) {
            Ok(_) => 200,
            Err(r) => r.status,
        }
    }

    #[test]
    fn paths_parse_into_routes() {
        assert_eq!(parse("GET", "/").unwrap(), Route::Overview);
        assert_eq!(parse("HEAD", "/?x=1").unwrap(), Route::Overview);
        assert_eq!(parse("GET", "/api/overview").unwrap(), Route::OverviewJson);
        assert_eq!(
            parse("GET", "/campaign/normal-r30.b_2/").unwrap(),
            Route::Campaign("normal-r30.b_2".into())
        );
        assert_eq!(
            parse("GET", "/api/campaign/demo/data?t=5").unwrap(),
            Route::CampaignData("demo".into())
        );
        assert_eq!(
            parse("GET", "/run/ABC123").unwrap(),
            Route::Run("abc123".into())
        );
        assert_eq!(
            parse("GET", "/run/abc/crack.svg").unwrap(),
            Route::Crack("abc".into())
        );
        assert_eq!(
            parse("GET", "/campaign/de%6Do").unwrap(),
            Route::Campaign("demo".into())
        );
        assert!(matches!(
            parse("GET", "/static/app.js").unwrap(),
            Route::Asset(_, _)
        ));
    }

    #[test]
    fn malformed_requests_are_400_unknown_paths_404_writes_405() {
        for url in [
            "/campaign/a%20b",
            "/campaign/a%zz",
            "/campaign/",
            "/campaign/x;drop",
            "/run/xyz",
            "/run/",
            "/api/run/12g4",
            &format!("/run/{}", "a".repeat(65)),
            &format!("/campaign/{}", "a".repeat(65)),
        ] {
            assert_eq!(status("GET", url), 400, "{url}");
        }
        for url in [
            "/nope",
            "/campaign/a/b",
            "/api",
            "/favicon.ico",
            "/static/x.js",
        ] {
            assert_eq!(status("GET", url), 404, "{url}");
        }
        for m in ["POST", "PUT", "DELETE", "PATCH", "OPTIONS"] {
            assert_eq!(status(m, "/"), 405, "{m}");
        }
        let r = parse("POST", "/api/overview").unwrap_err();
        assert_eq!(r.content_type, "application/json");
        let r = parse("GET", "/campaign/a b").unwrap_err();
        assert!(r.content_type.starts_with("text/html"));
        let body = String::from_utf8(r.body).unwrap();
        assert!(body.contains("is not a campaign name"), "{body}");
    }
}
