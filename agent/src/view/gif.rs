//! Animations of rendered frames ([`super::render`]) as GIF files, which a README or a browser plays.

use crate::error::{Error, Result};
use std::path::Path;

/// Writes `frames` (each `width * height * 3` sRGB bytes) to `out` as a looping GIF, `delay_cs`
/// hundredths of a second apart. Written to a temporary file beside `out` and moved into place, so that
/// a failure leaves no half-written file.
pub fn write_gif(out: &Path, width: usize, height: usize, frames: &[Vec<u8>], delay_cs: u16) -> Result<()> {
    let fail = |what: String| Error::file(out, None, what);
    let (w, h) = (u16::try_from(width), u16::try_from(height));
    let (Ok(w), Ok(h)) = (w, h) else {
        return Err(fail(format!("a GIF is at most 65535 pixels wide, got {width} x {height}")));
    };
    if frames.is_empty() {
        return Err(fail("no frames to write".into()));
    }
    let mut bytes = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut bytes, w, h, &[]).map_err(|e| fail(e.to_string()))?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| fail(e.to_string()))?;
        for rgb in frames {
            if rgb.len() != width * height * 3 {
                return Err(fail(format!("a frame of {} bytes is not {width} x {height} x 3", rgb.len())));
            }
            // Speed 10 of NeuQuant's 1-30: the scenes' few flat colours need no finer palette search.
            let mut frame = gif::Frame::from_rgb_speed(w, h, rgb, 10);
            frame.delay = delay_cs;
            encoder.write_frame(&frame).map_err(|e| fail(e.to_string()))?;
        }
    }
    let tmp = out.with_extension("gif.partial");
    std::fs::write(&tmp, &bytes).map_err(|e| fail(format!("cannot write: {e}")))?;
    std::fs::rename(&tmp, out).map_err(|e| fail(format!("cannot write: {e}")))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_become_a_looping_gif_and_bad_frames_are_named() {
        let dir = std::env::temp_dir().join(format!("agent-gif-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("a.gif");
        let frames = vec![vec![0u8; 4 * 2 * 3], vec![255u8; 4 * 2 * 3]];
        write_gif(&out, 4, 2, &frames, 4).unwrap();
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(&bytes[..6], b"GIF89a");
        let message = write_gif(&dir.join("b.gif"), 4, 2, &[vec![0u8; 5]], 4).unwrap_err().to_string();
        assert!(message.contains("a frame of 5 bytes is not 4 x 2 x 3"), "{message}");
        assert!(!dir.join("b.gif").exists(), "no half-written file");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
