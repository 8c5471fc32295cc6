//! # feedtrack-web
//!
//! The browser viewer. [`scene`] turns a scenario and each frame into vertex data (cable curves
//! from the solver), [`camera`] is the orbit camera, [`colormap`] the tension colours; on
//! `wasm32` the renderer (wgpu: WebGPU where the browser has it, else WebGL2) and the
//! JavaScript bindings (`Viewer`, `OfflineRun`, `run_bench`, …) are added. The page around it
//! is `static/` (index.html and the ES modules in `static/js/`).
#![warn(missing_docs)]

pub mod camera;
pub mod colormap;
pub mod scene;
mod turbo_table;

#[cfg(target_arch = "wasm32")]
mod bindings;
#[cfg(target_arch = "wasm32")]
mod render;
