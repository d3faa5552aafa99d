//! What sous's PNG charts share (`sous bench cutting --plot`, the trainer's training curves): the
//! bundled font and the PNG encoding of a drawn buffer.
//!
//! The font is DejaVu Sans cut down to ASCII and a few symbols (`assets/`, with its licence), so that
//! a chart has labels on any machine without a search of the system's fonts. Charts draw with
//! plotters' bitmap backend into an RGB buffer, which [`encode_png`] turns into a file's bytes.

use plotters::style::FontStyle;

/// The bundled font's bytes.
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");

/// The name under which [`font_family`] registers the bundled font with plotters.
pub const FONT_FAMILY: &str = "sous-sans";

/// Registers the bundled font with plotters (again is harmless) and returns its family name, for
/// `(family, size).into_font()`.
pub fn font_family() -> Result<&'static str, String> {
    plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT)
        .map_err(|_| "the bundled font does not load".to_string())?;
    Ok(FONT_FAMILY)
}

/// Encodes a `w` × `h` RGB buffer (8 bits a channel, rows top to bottom) as PNG.
pub fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_font_loads_and_a_buffer_becomes_a_png() {
        assert_eq!(font_family(), Ok(FONT_FAMILY));
        let png = encode_png(&[255; 4 * 3 * 3], 4, 3).expect("encodes");
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // A buffer of the wrong size is an error, not a panic.
        assert!(encode_png(&[0; 5], 4, 3).is_err());
    }
}
