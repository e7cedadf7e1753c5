// Robustness sweep helpers (pure).

/** Evenly spaced sweep values, rounded to 6 significant digits. */
export function linspace(a, b, n) {
  n = Math.max(1, Math.floor(n));
  if (n === 1) return [a];
  return Array.from({ length: n }, (_, i) => Number((a + ((b - a) * i) / (n - 1)).toPrecision(6)));
}

/** Sweep results sorted by the swept value, as uPlot columns: x, metric (stable), metric (unstable). */
export function sweepColumns(results, path, metric) {
  const rows = (results ?? []).map((r) => ({ x: r.params?.[path], m: r.metrics ?? {} })).filter((r) => Number.isFinite(r.x));
  rows.sort((a, b) => a.x - b.x);
  const xs = rows.map((r) => r.x);
  const val = (r) => {
    const v = r.m[metric];
    return typeof v === 'number' && Number.isFinite(v) ? v : null;
  };
  return {
    x: xs,
    stable: rows.map((r) => (r.m.stable !== false ? val(r) : null)),
    unstable: rows.map((r) => (r.m.stable === false ? val(r) : null)),
    line: rows.map(val),
    nStable: rows.filter((r) => r.m.stable !== false).length,
    rows,
  };
}
