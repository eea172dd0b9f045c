//! Size limits every crate holds images and frames to, so that a typo'd size or a hostile file is
//! refused with the limit named rather than exhausting memory.

/// The most pixels an image, camera frame or raster may have on a side.
pub const MAX_IMAGE_SIDE_PX: usize = 16_384;

/// The most pixels a camera's frame may have in all (16 megapixels).
pub const MAX_CAMERA_PIXELS: usize = 16_000_000;

/// The most pixels a content image or texture may have in all (50 megapixels: a large camera's
/// photo; a projector shows about one). Checked from the file's header, before decoding, so a
/// small file that claims a huge image costs nothing.
pub const MAX_CONTENT_PIXELS: usize = 50_000_000;
