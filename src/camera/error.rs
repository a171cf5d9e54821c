//! `CameraError`: why the camera could not start or render.

/// What can go wrong with the camera.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// No usable graphics adapter (a GPU, or Mesa's software Vulkan driver).
    #[error(
        "no graphics adapter found: the camera needs a GPU with a Vulkan, Metal or DX12 driver, or Mesa's software Vulkan driver (lavapipe; on Debian/Ubuntu: `apt-get install mesa-vulkan-drivers`)"
    )]
    NoAdapter,
    /// The adapter was found but refused to open a device.
    #[error("could not open a device on adapter '{adapter}': {source}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// What wgpu reported.
        source: wgpu::RequestDeviceError,
    },
    /// Camera parameters out of range.
    #[error("bad camera parameters: {0}")]
    Params(String),
    /// Reading the rendered image back from the GPU failed.
    #[error("reading the rendered image back failed: {0}")]
    Readback(String),
}
