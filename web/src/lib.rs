//! # feedtrack-web
//!
//! The browser viewer. [`scene`] turns a scenario and each frame into vertex data (cable curves
//! from the solver), [`playback`] a simulation's samples (the cables through the dynamic model's
//! nodes, the commanded equilibrium as a ghost), [`offline`] computes a simulation in the page
//! (the api crate's code, in pieces); [`camera`] is the orbit camera, [`colormap`] the tension
//! colours; on `wasm32` the renderer (wgpu: WebGPU where the browser has it, else WebGL2) and
//! the JavaScript bindings (`Viewer`, `OfflineRun`, `OfflineSimulation`, `run_bench`, …) are
//! added. The page around it is `static/` (index.html and the ES modules in `static/js/`).
#![warn(missing_docs)]

pub mod camera;
pub mod colormap;
pub mod offline;
pub mod playback;
pub mod primitives;
pub mod scene;
mod turbo_table;

#[cfg(target_arch = "wasm32")]
mod bindings;
#[cfg(target_arch = "wasm32")]
mod render;
