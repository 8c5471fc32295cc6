//! Telemetry ingest, a service of its own (REST and socket alike): a measurement is checked,
//! solved for the pose its lengths hold (the forward problem, warm from the previous one) on
//! the blocking pool — one at a time, a second waiting at most [`SLOT_WAIT`] before `busy` —,
//! compared with the pose the live engine commanded at its instant, committed to the store, and
//! only then answered and shown in the next frames. Nothing here runs on an async worker or
//! holds a lock the engine needs.

use std::sync::{Arc, Mutex};

use feedtrack_api::ops::Telemetry;
use feedtrack_api::wire::{MeasuredJson, TelemetryRequest};
use feedtrack_api::{ApiError, ErrorCode};
use tokio::sync::Semaphore;

use super::live::Engine;
use super::pool::Pool;
use super::store::Store;

/// The telemetry service.
pub struct Ingest {
    telemetry: Arc<Mutex<Telemetry>>,
    /// One measurement solved at a time (the solver is warm from the previous one).
    slot: Arc<Semaphore>,
    pool: Pool,
    store: Store,
    engine: Engine,
}

impl Ingest {
    /// Telemetry of `preset`, stored in `store`, compared with `engine`'s commands.
    pub fn new(preset: &str, pool: Pool, store: Store, engine: Engine) -> Result<Self, ApiError> {
        Ok(Self {
            telemetry: Arc::new(Mutex::new(Telemetry::new(preset)?)),
            slot: Arc::new(Semaphore::new(1)),
            pool,
            store,
            engine,
        })
    }

    /// Takes a measurement; its solution once it is committed.
    pub async fn ingest(&self, req: TelemetryRequest) -> Result<MeasuredJson, ApiError> {
        let permit = self.pool.slot(&self.slot, "telemetry").await?;
        let (telemetry, engine) = (self.telemetry.clone(), self.engine.clone());
        let (m, measured) = self
            .pool
            .blocking("telemetry", permit, move |_| {
                let now = engine.clock.utc();
                let mut t = telemetry.lock().unwrap_or_else(|p| p.into_inner());
                let m = t.check(&req, now)?;
                let commanded = engine.commanded(&m.utc);
                let measured = t.measure(&m, commanded.as_ref(), now)?;
                let text = serde_json::to_string(&req)
                    .map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))?;
                Ok::<_, ApiError>(((m.utc, text), measured))
            })
            .await??;
        let stored = serde_json::to_string(&measured)
            .map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))?;
        let (utc, text) = m;
        // (A full database is 507 storage_full, not 500: the store's own mapping.)
        self.store
            .insert_telemetry(utc.unix_ms(), text, stored)
            .await
            .map_err(ApiError::from)?;
        self.engine.measured(measured.clone(), utc);
        Ok(measured)
    }
}
