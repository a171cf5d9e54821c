//! `Gpu`: the graphics device the camera renders on. A real GPU when there is one, else Mesa's
//! software Vulkan driver (lavapipe). Never OpenGL: wgpu's GL backend fails on llvmpipe.

use super::error::CameraError;

/// lavapipe's rasteriser threads per core when `LP_NUM_THREADS` is unset.
const LAVAPIPE_THREADS_PER_CORE: usize = 2;

/// Gives lavapipe twice as many rasteriser threads as there are cores, unless
/// `LP_NUM_THREADS` is set already. Its default, one per core, rendered one view per
/// submission 1.10× slower here (16 paired rounds on 2 cores, README "Measured"). Other
/// drivers ignore the variable, and the pixels do not depend on it.
///
/// # Safety
/// It changes the process environment, so no other thread may be running: call it first
/// thing in `main`.
pub unsafe fn prefer_more_lavapipe_threads() {
    if std::env::var_os("LP_NUM_THREADS").is_none() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        // SAFETY: the caller guarantees that this is the only thread.
        unsafe {
            std::env::set_var(
                "LP_NUM_THREADS",
                (cores * LAVAPIPE_THREADS_PER_CORE).to_string(),
            )
        };
    }
}

/// An opened graphics device and its queue. Cheap to clone (wgpu handles are shared).
#[derive(Debug, Clone)]
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter reported about itself.
    pub info: wgpu::AdapterInfo,
}

impl Gpu {
    /// Opens the best adapter: a discrete GPU, else an integrated or virtual one, else a CPU
    /// (software) driver. Backends: Vulkan, Metal, DX12.
    pub fn new() -> Result<Self, CameraError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::PRIMARY;
        let instance = wgpu::Instance::new(desc);
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::PRIMARY));
        let adapter = adapters
            .into_iter()
            .min_by_key(|a| rank(a.get_info().device_type))
            .ok_or(CameraError::NoAdapter)?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("rivernav camera"),
            ..Default::default()
        }))
        .map_err(|source| CameraError::Device {
            adapter: info.name.clone(),
            source,
        })?;
        Ok(Self {
            device,
            queue,
            info,
        })
    }

    /// The adapter's name, backend, driver and driver version, e.g. "llvmpipe (LLVM 15.0.6,
    /// 256 bits) (Vulkan, llvmpipe, Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6))": speeds depend on
    /// the version.
    pub fn adapter_name(&self) -> String {
        let info = &self.info;
        let version = Some(&info.driver_info)
            .filter(|v| !v.is_empty())
            .map(|v| format!(", {v}"))
            .unwrap_or_default();
        format!(
            "{} ({:?}, {}{version})",
            info.name, info.backend, info.driver
        )
    }
}

/// Preference order of device types, lower first.
fn rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// A 2D texture of `layers` layers, one mip level, one sample.
pub(super) fn texture_2d(
    label: &str,
    width: u32,
    height: u32,
    layers: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureDescriptor<'_> {
    wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: layers,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    }
}
