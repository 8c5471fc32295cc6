-- wrk script: POST /api/v1/inverse for the fast-like preset at a tracking pose.
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '{"preset":"fast-like","pose":{"position_m":[-27.647,47.886,-151.92],"orientation":{"axis":[0.8660254,0.5,0],"angle_deg":14}}}'

done = function(summary, latency, requests)
  io.write(string.format('{"requests_per_s": %.0f, "p50_ms": %.3f, "p99_ms": %.3f, "max_ms": %.3f, "errors": %d, "non_2xx": %d}\n',
    summary.requests / (summary.duration / 1e6), latency:percentile(50) / 1000, latency:percentile(99) / 1000,
    latency.max / 1000, summary.errors.connect + summary.errors.read + summary.errors.write + summary.errors.timeout,
    summary.errors.status))
end
