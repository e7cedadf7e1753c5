// Scenario handling: defaults (SPEC 5), dotted paths, building a scenario from the controls.

/** The paper's scenario (SPEC 1 and 5); used until the presets arrive from the API. */
export const DEFAULT_SCENARIO = Object.freeze({
  controller: {
    outer_pole: 12, inner_pole: 110, design_tip_mass: 0.03, discretization: 'tustin', anti_windup: false,
    adaptive: { enabled: false, threshold: 0.5, min_window: 0.25, max_window: 1.0, blend: 0.1, min_tip_mass: 0.005, max_tip_mass: 1.0 },
  },
  plant: {
    tip_mass: 0.03, coulomb_friction: 0.02, stiffness: 1.585, length: 0.5, motor_inertia: 6.87e-5,
    viscous_friction: 1.041e-3, motor_constant: 0.21, gear_ratio: 50, voltage_limit: 10,
    beam_mass: 0, modes: 1, damping_ratio: 0,
  },
  sensors: { encoder_resolution: 7e-5, torque_noise: 0, seed: 0 },
  reference: { moves: [{ to: 1.0, start: 0.5, duration: 1.0 }] },
  duration: 3.0,
  sample_time: 0.002,
  disturbances: [],
});

export function clone(obj) {
  return obj === undefined ? undefined : JSON.parse(JSON.stringify(obj));
}

/** Read a dotted path (`plant.tip_mass`, `reference.moves.0.to`); undefined when absent. */
export function getPath(obj, path) {
  let cur = obj;
  for (const part of path.split('.')) {
    if (cur == null) return undefined;
    cur = cur[part];
  }
  return cur;
}

/** Set a dotted path in place, creating objects (or arrays for numeric parts) on the way. */
export function setPath(obj, path, value) {
  const parts = path.split('.');
  let cur = obj;
  for (let i = 0; i < parts.length - 1; i++) {
    const part = parts[i];
    if (cur[part] == null || typeof cur[part] !== 'object') {
      cur[part] = /^\d+$/.test(parts[i + 1]) ? [] : {};
    }
    cur = cur[part];
  }
  cur[parts[parts.length - 1]] = value;
  return obj;
}

/**
 * The scenario sent to the API: a copy of `base` (a preset's scenario) with every control value
 * written at its path. `lockMass` makes the design tip mass equal the true one.
 */
export function buildScenario(base, values, { lockMass = false } = {}) {
  const sc = clone(base ?? DEFAULT_SCENARIO);
  // no move at all (SPEC 8: the arm held while loads act): the move controls do not add one
  const still = Array.isArray(sc.reference?.moves) && sc.reference.moves.length === 0;
  for (const [path, value] of Object.entries(values)) {
    if (value === undefined || value === null) continue;
    if (still && path.startsWith('reference.moves.')) continue;
    if (typeof value === 'number' && !Number.isFinite(value)) continue;
    setPath(sc, path, value);
  }
  if (lockMass) {
    const m = getPath(sc, 'plant.tip_mass');
    if (m !== undefined) setPath(sc, 'controller.design_tip_mass', m);
  }
  if (!sc.reference || !Array.isArray(sc.reference.moves)) {
    sc.reference = clone(DEFAULT_SCENARIO.reference);
  }
  return sc;
}

/** Control values read from a scenario, for the given paths (missing ones fall back to defaults). */
export function valuesFromScenario(scenario, paths) {
  const out = {};
  for (const path of paths) {
    let v = getPath(scenario, path);
    if (v === undefined) v = getPath(DEFAULT_SCENARIO, path);
    out[path] = v;
  }
  return out;
}

/** The ideal twin of a scenario, overlaid as the paper overlays simulation on experiment:
 *  no Coulomb friction, a perfect encoder and noiseless gauges. */
export function idealScenario(scenario) {
  const sc = clone(scenario);
  setPath(sc, 'plant.coulomb_friction', 0);
  setPath(sc, 'sensors.encoder_resolution', 0);
  setPath(sc, 'sensors.torque_noise', 0);
  return sc;
}

/** Number of samples at t = 0, Ts, ..., duration (SPEC 4; same rounding as the core). */
export function sampleCount(scenario) {
  const d = scenario.duration ?? DEFAULT_SCENARIO.duration;
  const ts = scenario.sample_time ?? DEFAULT_SCENARIO.sample_time;
  return Math.floor(d / ts + 1e-9) + 1;
}
