//! A high-resolution still of the preview for terminals that speak the kitty graphics
//! protocol (kitty, WezTerm, Ghostty, Konsole…). Offered only where it is known to arrive:
//! never inside tmux or screen (where it would be dropped or left behind), never unless the
//! terminal says it is kitty-capable or the user asks with `SEPTET_GRAPHICS=kitty`.

use base64::Engine;

/// Whether to offer the kitty still view, from the environment.
pub fn supported() -> bool {
    match std::env::var("SEPTET_GRAPHICS").as_deref() {
        Ok("kitty") => return true,
        Ok("off") | Ok("none") => return false,
        _ => {}
    }
    if std::env::var_os("TMUX").is_some()
        || std::env::var("TERM").is_ok_and(|t| t.starts_with("screen") || t.starts_with("tmux"))
    {
        return false;
    }
    std::env::var_os("KITTY_WINDOW_ID").is_some()
        || std::env::var("TERM").is_ok_and(|t| t == "xterm-kitty" || t == "xterm-ghostty")
        || std::env::var("TERM_PROGRAM").is_ok_and(|t| t == "WezTerm" || t == "ghostty")
}

/// Escape sequences that show `rgba` (w × h, straight RGBA) over `cols × rows` cells at the
/// cursor, replacing septet's earlier image (id 7), without moving the cursor or answering.
pub fn show(rgba: &[u8], w: u32, h: u32, cols: u16, rows: u16) -> Vec<u8> {
    let data = base64::engine::general_purpose::STANDARD.encode(rgba);
    let chunks: Vec<&[u8]> = data.as_bytes().chunks(4096).collect();
    let mut out = Vec::with_capacity(data.len() + 64 * chunks.len());
    for (i, c) in chunks.iter().enumerate() {
        let more = (i + 1 < chunks.len()) as u8;
        if i == 0 {
            out.extend(
                format!("\x1b_Ga=T,i=7,f=32,s={w},v={h},c={cols},r={rows},C=1,q=2,m={more};")
                    .as_bytes(),
            );
        } else {
            out.extend(format!("\x1b_Gm={more};").as_bytes());
        }
        out.extend_from_slice(c);
        out.extend(b"\x1b\\");
    }
    out
}

/// Removes septet's image.
pub fn clear() -> &'static [u8] {
    b"\x1b_Ga=d,d=i,i=7,q=2\x1b\\"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_are_at_most_4096_and_the_last_says_so() {
        let rgba = vec![200u8; 64 * 48 * 4];
        let s = String::from_utf8(show(&rgba, 64, 48, 32, 12)).unwrap();
        let parts: Vec<&str> = s.split("\x1b\\").filter(|p| !p.is_empty()).collect();
        assert!(parts.len() > 1);
        assert!(parts[0].starts_with("\x1b_Ga=T,i=7,f=32,s=64,v=48,c=32,r=12,C=1,q=2,m=1;"));
        assert!(parts.last().unwrap().starts_with("\x1b_Gm=0;"));
        for p in &parts {
            let payload = p.split(';').nth(1).unwrap();
            assert!(payload.len() <= 4096);
        }
        let joined: String = parts.iter().map(|p| p.split(';').nth(1).unwrap()).collect();
        assert_eq!(
            base64::engine::general_purpose::STANDARD
                .decode(joined)
                .unwrap(),
            rgba
        );
    }
}
