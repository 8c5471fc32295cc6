//! The wgpu renderer: one pass, three pipelines (opaque meshes, ribbons, the transparent bowl).

use std::sync::{Arc, Mutex};

use wgpu::util::DeviceExt;

use crate::scene::{MeshVertex, Segment};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    viewport: [f32; 2],
    pixel_ratio: f32,
    srgb_target: f32,
    light_dir: [f32; 4],
}

/// A growable GPU buffer.
struct Dyn {
    buf: wgpu::Buffer,
    cap: u64,
    len: u32,
    usage: wgpu::BufferUsages,
}

impl Dyn {
    fn new(device: &wgpu::Device, usage: wgpu::BufferUsages) -> Self {
        let cap = 4096;
        Self {
            buf: device.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size: cap,
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            cap,
            len: 0,
            usage,
        }
    }
    fn upload<T: bytemuck::Pod>(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, data: &[T]) {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let need = (bytes.len() as u64).max(4);
        if need > self.cap {
            self.cap = need.next_power_of_two();
            self.buf = device.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size: self.cap,
                usage: self.usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        if !bytes.is_empty() {
            queue.write_buffer(&self.buf, 0, bytes);
        }
        self.len = data.len() as u32;
    }
}

/// Everything on the GPU.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    depth: wgpu::TextureView,
    globals: wgpu::Buffer,
    bind: wgpu::BindGroup,
    seg_pipe: wgpu::RenderPipeline,
    mesh_pipe: wgpu::RenderPipeline,
    glass_pipe: wgpu::RenderPipeline,
    static_segs: Dyn,
    static_mesh: Dyn,
    static_glass: Dyn,
    dyn_segs: Dyn,
    dyn_mesh: Dyn,
    srgb: bool,
    /// `webgpu` or `webgl2`.
    pub backend: &'static str,
    /// The first uncaptured GPU error, if any.
    pub error: Arc<Mutex<Option<String>>>,
    pixel_ratio: f32,
}

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

fn depth_view(device: &wgpu::Device, w: u32, h: u32) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d {
                width: w.max(1),
                height: h.max(1),
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor::default())
}

impl Renderer {
    /// Sets up wgpu on `canvas`: WebGPU when `webgpu` (the caller checked the browser has it),
    /// else WebGL2.
    pub async fn new(canvas: web_sys::HtmlCanvasElement, webgpu: bool) -> Result<Self, String> {
        let (w, h) = (canvas.width().max(1), canvas.height().max(1));
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = if webgpu {
            wgpu::Backends::BROWSER_WEBGPU
        } else {
            wgpu::Backends::GL
        };
        let instance = wgpu::Instance::new(desc);
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| format!("cannot create the surface: {e}"))?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::default(),
                force_fallback_adapter: false,
                compatible_surface: Some(&surface),
                apply_limit_buckets: false,
            })
            .await
            .map_err(|e| format!("no graphics adapter: {e}"))?;
        let backend = match adapter.get_info().backend {
            wgpu::Backend::BrowserWebGpu => "webgpu",
            _ => "webgl2",
        };
        let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("feedtrack"),
                required_features: wgpu::Features::empty(),
                required_limits: limits,
                ..Default::default()
            })
            .await
            .map_err(|e| format!("cannot open the device: {e}"))?;
        let error = Arc::new(Mutex::new(None));
        {
            let error = error.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                if let Ok(mut slot) = error.lock()
                    && slot.is_none()
                {
                    *slot = Some(e.to_string());
                }
            }));
        }
        let caps = surface.get_capabilities(&adapter);
        // An explicit, non-sRGB format where offered (WebGPU lists Rgba8Unorm/Bgra8Unorm, WebGL
        // Rgba8UnormSrgb first): the shader then writes the same sRGB values on both.
        let format = [
            wgpu::TextureFormat::Rgba8Unorm,
            wgpu::TextureFormat::Bgra8Unorm,
        ]
        .into_iter()
        .find(|f| caps.formats.contains(f))
        .or_else(|| caps.formats.first().copied())
        .ok_or("the surface offers no format")?;
        let mut config = surface
            .get_default_config(&adapter, w, h)
            .ok_or("the surface is not supported by the adapter")?;
        config.format = format;
        config.view_formats = vec![];
        config.present_mode = wgpu::PresentMode::Fifo;
        surface.configure(&device, &config);

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shaders"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shaders.wgsl").into()),
        });
        let globals = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("globals"),
            contents: bytemuck::bytes_of(&Globals {
                view_proj: [[0.0; 4]; 4],
                viewport: [w as f32, h as f32],
                pixel_ratio: 1.0,
                srgb_target: 0.0,
                light_dir: [0.3, -0.4, 0.87, 0.0],
            }),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: None,
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: None,
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let blend = Some(wgpu::ColorTargetState {
            format,
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
            write_mask: wgpu::ColorWrites::ALL,
        });
        let targets = [blend];
        let depth = |write: bool| {
            Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(write),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            })
        };
        let seg_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Segment>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4, 3 => Float32x4],
        };
        let mesh_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4],
        };
        let pipeline = |label: &str,
                        vs: &str,
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        depth_write: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: depth(depth_write),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_color"),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let seg_pipe = pipeline("ribbons", "vs_seg", &[Some(seg_layout)], true);
        let mesh_pipe = pipeline("mesh", "vs_mesh", &[Some(mesh_layout.clone())], true);
        let glass_pipe = pipeline("glass", "vs_mesh", &[Some(mesh_layout)], false);
        let vb = wgpu::BufferUsages::VERTEX;
        Ok(Self {
            depth: depth_view(&device, w, h),
            static_segs: Dyn::new(&device, vb),
            static_mesh: Dyn::new(&device, vb),
            static_glass: Dyn::new(&device, vb),
            dyn_segs: Dyn::new(&device, vb),
            dyn_mesh: Dyn::new(&device, vb),
            srgb: format.is_srgb(),
            device,
            queue,
            surface,
            config,
            globals,
            bind,
            seg_pipe,
            mesh_pipe,
            glass_pipe,
            backend,
            error,
            pixel_ratio: 1.0,
        })
    }

    /// Drawing size in device pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.config.width, self.config.height)
    }

    /// New drawing size (device pixels) and device pixel ratio.
    pub fn resize(&mut self, w: u32, h: u32, pixel_ratio: f32) {
        let (w, h) = (w.clamp(1, 8192), h.clamp(1, 8192));
        self.pixel_ratio = pixel_ratio.clamp(0.5, 8.0);
        if (w, h) != (self.config.width, self.config.height) {
            self.config.width = w;
            self.config.height = h;
            self.surface.configure(&self.device, &self.config);
            self.depth = depth_view(&self.device, w, h);
        }
    }

    /// Uploads the static scene.
    pub fn set_static(&mut self, segs: &[Segment], mesh: &[MeshVertex], glass: &[MeshVertex]) {
        self.static_segs.upload(&self.device, &self.queue, segs);
        self.static_mesh.upload(&self.device, &self.queue, mesh);
        self.static_glass.upload(&self.device, &self.queue, glass);
    }

    /// Uploads a frame's geometry.
    pub fn set_dynamic(&mut self, segs: &[Segment], mesh: &[MeshVertex]) {
        self.dyn_segs.upload(&self.device, &self.queue, segs);
        self.dyn_mesh.upload(&self.device, &self.queue, mesh);
    }

    /// Draws one frame with `view_proj`.
    pub fn draw(&mut self, view_proj: [[f32; 4]; 4]) -> Result<(), String> {
        let g = Globals {
            view_proj,
            viewport: [self.config.width as f32, self.config.height as f32],
            pixel_ratio: self.pixel_ratio,
            srgb_target: if self.srgb { 1.0 } else { 0.0 },
            light_dir: [0.3, -0.4, 0.87, 0.0],
        };
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&g));
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.device, &self.config);
                return Ok(());
            }
            _ => return Ok(()),
        };
        let view = frame
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(self.background()),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.bind, &[]);
            pass.set_pipeline(&self.mesh_pipe);
            for m in [&self.static_mesh, &self.dyn_mesh] {
                if m.len > 0 {
                    pass.set_vertex_buffer(0, m.buf.slice(..));
                    pass.draw(0..m.len, 0..1);
                }
            }
            pass.set_pipeline(&self.seg_pipe);
            for s in [&self.static_segs, &self.dyn_segs] {
                if s.len > 0 {
                    pass.set_vertex_buffer(0, s.buf.slice(..));
                    pass.draw(0..6, 0..s.len);
                }
            }
            if self.static_glass.len > 0 {
                pass.set_pipeline(&self.glass_pipe);
                pass.set_vertex_buffer(0, self.static_glass.buf.slice(..));
                pass.draw(0..self.static_glass.len, 0..1);
            }
        }
        self.queue.submit([enc.finish()]);
        self.queue.present(frame);
        Ok(())
    }

    fn background(&self) -> wgpu::Color {
        // #16202e in sRGB; linear when the target is sRGB.
        let c = [
            0x16 as f64 / 255.0,
            0x20 as f64 / 255.0,
            0x2e as f64 / 255.0,
        ];
        let f = |x: f64| {
            if !self.srgb {
                x
            } else if x <= 0.04045 {
                x / 12.92
            } else {
                ((x + 0.055) / 1.055).powf(2.4)
            }
        };
        wgpu::Color {
            r: f(c[0]),
            g: f(c[1]),
            b: f(c[2]),
            a: 1.0,
        }
    }
}
