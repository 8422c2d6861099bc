//! The read-back ring: each drawn frame is copied into one of `RING` staging buffers and mapped,
//! so the GPU draws ahead while the oldest frame is read; frames come back in drawing order.

use std::collections::VecDeque;
use std::sync::mpsc;

use crate::{Frame, GpuError, RenderError};

/// Frames in flight between drawing and read-back.
pub(crate) const RING: usize = 3;

/// A frame drawn and not yet read.
struct InFlight {
    slot: usize,
    index: u64,
    t: f64,
    submission: wgpu::SubmissionIndex,
    mapped: mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

/// The staging buffers and the frames in them.
pub(crate) struct Readback {
    width: u32,
    height: u32,
    /// Bytes per row in a staging buffer (aligned for the copy).
    row_bytes: u32,
    slots: Vec<wgpu::Buffer>,
    in_flight: VecDeque<InFlight>,
}

impl Readback {
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Self {
        let row_bytes = (4 * width).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let slots = (0..RING)
            .map(|_| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("read-back"),
                    size: row_bytes as u64 * height as u64,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                })
            })
            .collect();
        Self { width, height, row_bytes, slots, in_flight: VecDeque::new() }
    }

    /// Every slot holds a frame not yet read.
    pub fn is_full(&self) -> bool {
        self.in_flight.len() == RING
    }

    /// A slot no frame in flight holds.
    pub fn free_slot(&self) -> usize {
        (0..RING).find(|s| !self.in_flight.iter().any(|f| f.slot == *s)).unwrap_or(0)
    }

    /// Records the copy of `frame` into `slot`.
    pub fn copy(&self, enc: &mut wgpu::CommandEncoder, frame: &wgpu::Texture, slot: usize) {
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: frame,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.slots[slot],
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.row_bytes),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d { width: self.width, height: self.height, depth_or_array_layers: 1 },
        );
    }

    /// Maps `slot` once `submission` (frame `index`, time `t`) is done.
    pub fn map(&mut self, slot: usize, index: u64, t: f64, submission: wgpu::SubmissionIndex) {
        let (tx, rx) = mpsc::channel();
        self.slots[slot].slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.in_flight.push_back(InFlight { slot, index, t, submission, mapped: rx });
    }

    /// Waits for the oldest frame in flight and reads it.
    pub fn take_oldest(&mut self, device: &wgpu::Device) -> Result<Option<Frame>, RenderError> {
        let Some(f) = self.in_flight.pop_front() else { return Ok(None) };
        wait(device, f.submission.clone())?;
        f.mapped
            .recv()
            .map_err(|_| RenderError::Device("the read-back was dropped".into()))?
            .map_err(GpuError::ReadBack)?;
        let (w, h) = (self.width as usize, self.height as usize);
        let mut rgba = Vec::with_capacity(4 * w * h);
        {
            let view = self.slots[f.slot].slice(..).get_mapped_range().map_err(GpuError::from)?;
            for row in view.chunks_exact(self.row_bytes as usize).take(h) {
                rgba.extend_from_slice(&row[..4 * w]);
            }
        }
        self.slots[f.slot].unmap();
        Ok(Some(Frame { index: f.index, t: f.t, width: self.width, height: self.height, rgba }))
    }
}

/// Waits for submission `s`.
pub(crate) fn wait(device: &wgpu::Device, s: wgpu::SubmissionIndex) -> Result<(), RenderError> {
    device
        .poll(wgpu::PollType::Wait { submission_index: Some(s), timeout: None })
        .map(|_| ())
        .map_err(|e| GpuError::Poll(e).into())
}
