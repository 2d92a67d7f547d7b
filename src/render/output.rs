//! Files the renderer writes: PNG frames and the `--stats` JSON (DESIGN §9). Every file is
//! written under a temporary name in its folder and renamed, so an interrupted run leaves no
//! half-written file behind.

use super::FrameImage;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` through a temporary file in the same folder.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = temp_name(path);
    std::fs::write(&tmp, bytes).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot write {}: {e}", path.display())
    })?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot write {}: {e}", path.display())
    })
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Encodes a frame as an 8-bit sRGB PNG.
pub fn png_bytes(img: &FrameImage) -> Result<Vec<u8>, String> {
    png_rgb(&img.srgb8(), img.width, img.height)
}

/// Encodes 8-bit RGB pixels, row by row, as a PNG.
pub fn png_rgb(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let enc = image::codecs::png::PngEncoder::new(std::io::Cursor::new(&mut out));
    image::ImageEncoder::write_image(enc, rgb, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(out)
}

/// Frame `index`'s PNG in `dir`: `dir/frame_NNNN.png`.
pub fn png_path(dir: &Path, index: u32) -> PathBuf {
    dir.join(format!("frame_{index:04}.png"))
}

/// Writes frame `index` as `dir/frame_NNNN.png` and returns the path.
pub fn write_png(dir: &Path, index: u32, img: &FrameImage) -> Result<PathBuf, String> {
    let path = png_path(dir, index);
    write_atomic(&path, &png_bytes(img)?)?;
    Ok(path)
}

/// Makes `dir` (and its parents) and checks that a file can be written in it, before any
/// frame is rendered.
pub fn prepare_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create output folder {}: {e}", dir.display()))?;
    let probe = dir.join(format!(".hart-write-test.{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| format!("output folder {} is not writable: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}
