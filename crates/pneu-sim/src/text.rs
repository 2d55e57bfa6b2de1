//! Quoting user-supplied text in messages: [`excerpt`] for one name or
//! value, [`bounded_message`] for a whole message as the command prints it.

#[cfg(test)]
mod tests;

/// The most characters of user text a message quotes.
pub const EXCERPT_CHARS: usize = 80;

/// `text` as a message quotes it: control and invisible format characters
/// escaped (`\n`, `\t`, `\u{1b}`, `\u{202e}`), at most [`EXCERPT_CHARS`]
/// characters, and a longer text cut with an ellipsis and its total length
/// (`abc… (100000 characters)`).
/// Every message that echoes a name, a key, a value or a line the user
/// gave goes through it.
pub fn excerpt(text: &str) -> String {
    excerpt_of(text, EXCERPT_CHARS)
}

/// The longest line of a printed message (characters).
pub const MESSAGE_LINE_CHARS: usize = 400;

/// The most lines of a printed message.
pub const MESSAGE_LINES: usize = 40;

/// `message` as the command prints it: each line cut like an [`excerpt`]
/// at [`MESSAGE_LINE_CHARS`] (a parser's quote of a 200 KB line stays
/// short), control characters escaped, at most [`MESSAGE_LINES`] lines
/// and a last line saying how many were left out.
pub fn bounded_message(message: &str) -> String {
    let mut out = String::new();
    let mut lines = message.split('\n');
    for (n, line) in lines.by_ref().enumerate() {
        if n == MESSAGE_LINES {
            let left = 1 + lines.count();
            out.push_str(&format!("\n… ({left} more lines)"));
            break;
        }
        if n > 0 {
            out.push('\n');
        }
        out.push_str(&excerpt_of(line, MESSAGE_LINE_CHARS));
    }
    out
}

/// [`excerpt`] with at most `max` characters quoted.
fn excerpt_of(text: &str, max: usize) -> String {
    let mut out = String::with_capacity(text.len().min(4 * max) + 32);
    for (shown, (at, c)) in text.char_indices().enumerate() {
        if shown == max {
            let total = shown + text[at..].chars().count();
            out.push_str(&format!("… ({total} characters)"));
            return out;
        }
        if escaped(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Whether a message shows `c` escaped: control characters, and the
/// invisible format characters that reorder or hide text on a terminal
/// (zero-width and bidirectional marks and overrides).
fn escaped(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{200b}'..='\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{feff}')
}
