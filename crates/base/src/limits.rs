//! Size limits every crate holds images and frames to, so that a typo'd size or a hostile file is
//! refused with the limit named rather than exhausting memory.

/// The most pixels an image, camera frame or raster may have on a side.
pub const MAX_IMAGE_SIDE_PX: usize = 16_384;

/// The most pixels a camera's frame may have in all (16 megapixels).
pub const MAX_CAMERA_PIXELS: usize = 16_000_000;
