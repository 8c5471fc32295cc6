//! `POST /api/v1/simulate` computed in the page (the offline mode), in pieces so that the page
//! stays responsive: the api crate's own [`SimulationStream`] and [`SimulationEncoder`], so the
//! answer is byte for byte the one `feedtrack_api::ops::simulate` (the server's JSON) gives.

use feedtrack_api::encode::TrajectoryFormat;
use feedtrack_api::encode::simulate::SimulationEncoder;
use feedtrack_api::ops::{SimNext, SimulationStream, simulation_stream};
use feedtrack_api::wire::simulate::SimulateRequest;
use feedtrack_api::{ApiError, ErrorBody, parse};

/// A simulation being computed piece by piece into its JSON answer.
pub struct ChunkedSimulation {
    stream: SimulationStream,
    enc: SimulationEncoder,
    buf: Vec<u8>,
    error: Option<ApiError>,
    emitted: usize,
    done: bool,
}

impl std::fmt::Debug for ChunkedSimulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ChunkedSimulation")
            .field("emitted", &self.emitted)
            .field("total", &self.stream.len())
            .field("done", &self.done)
            .finish()
    }
}

impl ChunkedSimulation {
    /// Parses and checks `request` (the JSON of `POST /api/v1/simulate`), finds the starting
    /// equilibrium and builds the model; refused with the error body the server would send.
    pub fn new(request: &str) -> Result<ChunkedSimulation, ErrorBody> {
        let req: SimulateRequest = parse(request.as_bytes()).map_err(|e| e.body())?;
        let stream = simulation_stream(&req).map_err(|e| e.body())?;
        let mut enc = SimulationEncoder::new(TrajectoryFormat::Json, stream.cables());
        let mut buf = Vec::new();
        enc.start(&mut buf, stream.header());
        Ok(ChunkedSimulation {
            stream,
            enc,
            buf,
            error: None,
            emitted: 0,
            done: false,
        })
    }

    /// Samples of the whole run.
    pub fn total(&self) -> usize {
        self.stream.len()
    }

    /// Samples computed so far.
    pub fn emitted(&self) -> usize {
        self.emitted
    }

    /// Whether the run has ended (every sample, or a failure).
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Runs until `go_on` says stop (asked before every piece of at most a second of simulated
    /// time) or the run ends; returns whether it has ended.
    pub fn advance(&mut self, go_on: &mut dyn FnMut() -> bool) -> bool {
        while !self.done {
            match self.stream.next_sample(go_on) {
                SimNext::Sample(s) => {
                    self.enc.sample(&mut self.buf, &s);
                    self.emitted += 1;
                }
                SimNext::Failed(e) => {
                    self.error = Some(e);
                    self.done = true;
                }
                SimNext::Done => self.done = true,
                SimNext::Stopped => break,
            }
        }
        self.done
    }

    /// The answer: the samples computed, the summary and, when the run failed, its error (the
    /// same document as the server's; call after [`advance`](Self::advance) says done).
    pub fn finish(mut self) -> String {
        let summary = self.stream.summary();
        self.enc
            .finish(&mut self.buf, &summary, self.error.as_ref());
        String::from_utf8(self.buf).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_computes_the_servers_answer_in_pieces() {
        let request = r#"{"preset": "fast-like", "duration_s": 3, "output_step_s": 0.5,
            "loads": {"t_s": [0, 1, 1.5], "force_n": [[0, 0, 0], [20000, 0, 0], [0, 0, 0]]},
            "curves": true}"#;
        let mut sim = ChunkedSimulation::new(request).unwrap();
        assert_eq!(sim.total(), 7);
        // One piece at a time.
        let mut pieces = 0;
        loop {
            let mut asked = 0;
            let done = sim.advance(&mut || {
                asked += 1;
                asked == 1
            });
            pieces += 1;
            if done {
                break;
            }
            assert!(pieces < 100);
        }
        assert!(pieces >= 7, "{pieces} pieces");
        assert_eq!(sim.emitted(), 7);
        let ours: serde_json::Value = serde_json::from_str(&sim.finish()).unwrap();
        let req: SimulateRequest = parse(request.as_bytes()).unwrap();
        let server = feedtrack_api::ops::simulate(&req).unwrap();
        assert_eq!(ours, server);
        assert!(ours["samples"][3]["cables"][0]["points_m"].is_array());
    }

    #[test]
    fn the_answer_plays_with_every_cable_from_the_cabin_to_its_anchor() {
        use crate::playback::{Playback, build_sim_dynamic};
        use crate::scene::build_static;
        let request = r#"{"preset": "fast-like", "duration_s": 1, "output_step_s": 0.5,
            "curves": true}"#;
        let mut sim = ChunkedSimulation::new(request).unwrap();
        assert!(sim.advance(&mut || true));
        let text = sim.finish();
        let run = feedtrack_api::ops::LiveRun::with_scene(1, "fast-like", None).unwrap();
        let system = run.scenario.system.to_system().unwrap();
        let stat = build_static(&run.scenario, &system);
        let pb = Playback::from_answer(&text, system.cables.len()).unwrap();
        assert_eq!(pb.len(), 3);
        let f = &pb.frames[2];
        for (c, spec) in f.cables.iter().zip(&system.cables) {
            let at = f.pose.position_m + f.pose.orientation * spec.attachment_m;
            let (a, b) = (c.points[0], *c.points.last().unwrap());
            for i in 0..3 {
                assert!((a[i] as f64 - at[i]).abs() < 1e-3, "{a:?} vs {at:?}");
                assert!((b[i] as f64 - spec.anchor_m[i]).abs() < 1e-3, "{b:?}");
            }
            assert!(c.tension_body_n > 0.0 && c.tension_anchor_n > c.tension_body_n);
        }
        let d = build_sim_dynamic(&system, &pb, 2, &stat, true);
        assert_eq!(d.cable_labels.len(), system.cables.len());
    }

    #[test]
    fn a_refusal_is_the_servers_error_body() {
        let e = ChunkedSimulation::new(
            r#"{"preset": "fast-like", "duration_s": -1, "output_step_s": 0.1}"#,
        )
        .unwrap_err();
        assert_eq!(e.error.field.as_deref(), Some("duration_s"));
        let e = ChunkedSimulation::new("{").unwrap_err();
        assert_eq!(e.error.code.as_str(), "malformed_json");
    }
}
