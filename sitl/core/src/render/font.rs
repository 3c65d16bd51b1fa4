//! The font plotters draws text in: [`FONT_PATH`], registered once per process by [`ensure_font`].

use std::sync::OnceLock;

use plotters::style::FontStyle;

use super::RenderError;

/// The font the pictures' text uses (scripts/bootstrap.sh installs fonts-dejavu-core).
pub const FONT_PATH: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// Registers [`FONT_PATH`] as plotters' sans-serif font, once per process. Anything that draws text
/// with plotters (these maps, the trainer's curves) calls this first.
pub fn ensure_font() -> Result<(), RenderError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    let result = REGISTERED.get_or_init(|| {
        let bytes = std::fs::read(FONT_PATH)
            .map_err(|e| format!("{e} (scripts/bootstrap.sh installs fonts-dejavu-core)"))?;
        // plotters keeps fonts for the life of the process; this is read once.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        for style in [FontStyle::Normal, FontStyle::Bold] {
            plotters::style::register_font("sans-serif", style, bytes)
                .map_err(|_| "not a TrueType/OpenType font".to_string())?;
        }
        Ok(())
    });
    result.clone().map_err(|message| RenderError::Font { file: FONT_PATH.into(), message })
}
