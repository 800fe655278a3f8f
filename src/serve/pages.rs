//! The HTML around every page: the document head (the style sheet and script served
//! by this server, nothing from elsewhere: the pages work offline), a `data-page`
//! and `data-subject` on the body that tell the script what to draw, and the error
//! page. [`esc`] escapes text for HTML.

/// `s` escaped for HTML text and attribute values.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A whole page: `title`, the page kind (`overview`, `campaign`, `run`, `error`) and
/// its subject (a campaign name, a job key) for the script, and the `body` HTML.
pub fn layout(title: &str, kind: &str, subject: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<link rel=\"stylesheet\" href=\"/static/style.css\">\n\
         <script src=\"/static/app.js\" defer></script>\n</head>\n\
         <body data-page=\"{}\" data-subject=\"{}\">\n<main>\n{body}\n</main>\n\
         <footer>shatter {} · read-only view of the store</footer>\n</body>\n</html>\n",
        esc(title),
        esc(kind),
        esc(subject),
        esc(&crate::code_version()),
    )
}

/// The page of an error reply: the status and what was wrong.
pub fn error_page(status: u16, message: &str) -> String {
    layout(
        &format!("shatter: {status}"),
        "error",
        "",
        &format!(
            "<p class=\"crumbs\"><a href=\"/\">campaigns</a></p>\n<h1>{status}</h1>\n\
             <p class=\"error\">{}</p>",
            esc(message)
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped() {
        assert_eq!(
            esc("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        let p = error_page(404, "no <campaign>");
        assert!(
            p.contains("no &lt;campaign&gt;") && p.contains("<h1>404</h1>"),
            "{p}"
        );
        assert!(!p.contains("http://") && !p.contains("https://"), "{p}");
    }
}
