//! A frame's size in pixels and the size its screen images are allocated
//! at: the same, unless a host asked for dynamic resolution
//! (`CoreSettings::max_render_size`), where every per-slot image is made
//! once at the maximum and each frame uses its top-left `size` corner. The
//! shaders read only that corner: every size they use comes from the push
//! constants, never from `imageSize`.

/// A render size and the allocation it lies in (`size ≤ alloc` per axis).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Screen {
    /// The pixels this frame computes.
    pub size: [u32; 2],
    /// The extent its images are allocated at.
    pub alloc: [u32; 2],
}

impl Screen {
    /// Images exactly the frame's size.
    pub fn exact(size: [u32; 2]) -> Screen {
        Screen { size, alloc: size }
    }

    /// The trace-resolution screen: both sizes divided by `factor`,
    /// rounding up (`gbuffer_downsample::trace_size`).
    pub fn scaled(self, factor: u32) -> Screen {
        use super::gbuffer_downsample::trace_size;
        Screen { size: trace_size(self.size, factor), alloc: trace_size(self.alloc, factor) }
    }

    /// The allocated extent of `tiles` images of this screen stacked
    /// vertically; tile k starts at row k·`size[1]`, so the stack fits.
    pub fn extent(self, tiles: u32) -> [u32; 3] {
        [self.alloc[0], self.alloc[1] * tiles, 1]
    }
}

#[cfg(test)]
mod tests {
    use super::Screen;

    #[test]
    fn a_scaled_screen_keeps_its_size_inside_the_allocation() {
        for w in 1..=40u32 {
            for max in w..=44 {
                for factor in 1..=4 {
                    let s = Screen { size: [w, w + 1], alloc: [max, max + 1] }.scaled(factor);
                    assert!(s.size[0] <= s.alloc[0] && s.size[1] <= s.alloc[1], "{w} in {max} / {factor}: {s:?}");
                    let tiles = 3;
                    assert!(s.size[1] * tiles <= s.extent(tiles)[1]);
                }
            }
        }
    }
}
