-- wrk script: POST /api/v1/telemetry with the fast-like lengths at the zenith pose (the
-- lengths of POST /api/v1/inverse {"preset":"fast-like","pose":{"position_m":[0,0,-161.67]}}).
--   wrk -t2 -c16 -d10s -s bench/telemetry.lua --latency http://127.0.0.1:8080/api/v1/telemetry
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '{"utc":"2026-12-15T00:00:00Z","unstretched_lengths_m":[327.46546633615105,327.46546633615105,327.4654663361512,327.46546633615105,327.46546633615105,327.46546633615105]}'
