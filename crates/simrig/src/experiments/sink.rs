//! How an experiment hands its results to whoever runs it: progress bars for its phases, lines
//! for the user and images to keep. The experiments do no IO; the app behind [`Sink`] writes
//! the images (PNG) and prints the lines.

use optics::Progress;

/// An 8-bit image an experiment produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Image<'a> {
    /// One byte a pixel, row-major.
    Gray {
        /// Pixels across.
        width: usize,
        /// Pixels down.
        height: usize,
        /// The pixels.
        pixels: &'a [u8],
    },
    /// Three bytes (R, G, B) a pixel, row-major.
    Rgb {
        /// Pixels across.
        width: usize,
        /// Pixels down.
        height: usize,
        /// The pixels.
        pixels: &'a [u8],
    },
}

/// What an experiment reports to while it runs.
pub trait Sink {
    /// A progress display for a phase `what`, counting `unit`s; finished when dropped.
    fn phase(&self, what: &str, unit: &str) -> Box<dyn Progress + '_>;
    /// A line for the user.
    fn say(&self, line: &str);
    /// Keep `image` as `name` (a relative path such as `ir-touch.png` or `ir-segment/0001.png`).
    fn image(&self, name: &str, image: Image<'_>) -> Result<(), String>;
}

/// A sink that keeps nothing and says nothing (tests, benches).
impl Sink for () {
    fn phase(&self, _: &str, _: &str) -> Box<dyn Progress + '_> {
        Box::new(())
    }
    fn say(&self, _: &str) {}
    fn image(&self, _: &str, _: Image<'_>) -> Result<(), String> {
        Ok(())
    }
}

/// Keep `image` through `sink`, its error as this crate's.
pub(crate) fn keep(sink: &dyn Sink, name: &str, image: Image<'_>) -> crate::Result<()> {
    sink.image(name, image).map_err(|reason| crate::SimError::Output { name: name.into(), reason })
}
