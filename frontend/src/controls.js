// The dashboard's controls: one range slider + number box per numeric field (the slider's
// `name` is the field path), grouped as on the page. UI ranges are practical, narrower than the
// API's validation bounds (GET /api/v1/fields), which the number boxes respect.

/**
 * One numeric control: a slider over [min, max] in steps of `step`, for the field at `path`.
 * @typedef {{path: string, label: string, sym?: string, unit: string, min: number, max: number,
 *   step: number, help: string}} ControlDef
 */

/** @type {{title: string, controls: ControlDef[]}[]} */
export const CONTROL_GROUPS = [
  {
    title: 'Controller',
    controls: [
      { path: 'controller.outer_pole', label: 'Outer pole a', sym: 'a', unit: 'rad/s', min: 1, max: 80, step: 0.5,
        help: 'Triple closed-loop pole of the tip loop at s = −a' },
      { path: 'controller.inner_pole', label: 'Inner pole p', sym: 'p', unit: 'rad/s', min: 20, max: 800, step: 1,
        help: 'Quadruple closed-loop pole of the motor loop at s = −p' },
      { path: 'controller.design_tip_mass', label: 'Design tip mass', unit: 'kg', min: 0.005, max: 0.2, step: 0.001,
        help: 'Tip mass the controller assumes (sets ω0 of the design)' },
    ],
  },
  {
    title: 'Plant',
    controls: [
      { path: 'plant.tip_mass', label: 'True tip mass m', unit: 'kg', min: 0.005, max: 0.2, step: 0.001,
        help: 'The real payload, unknown to the controller' },
      { path: 'plant.coulomb_friction', label: 'Coulomb friction Gc', unit: 'N m', min: 0, max: 0.15, step: 0.001,
        help: 'Stick-slip friction on the motor shaft' },
      { path: 'plant.voltage_limit', label: 'Voltage limit', unit: 'V', min: 1, max: 30, step: 0.5,
        help: 'Servo-amplifier saturation ±u_max' },
      { path: 'plant.beam_mass', label: 'Beam mass ρAL', unit: 'kg', min: 0, max: 0.05, step: 0.0005,
        help: 'Mass of the beam (0: the paper’s massless beam, one mode)' },
      { path: 'plant.modes', label: 'Flexible modes', unit: '-', min: 1, max: 4, step: 1,
        help: 'Modes of the true beam (more than one needs a beam mass)' },
      { path: 'plant.damping_ratio', label: 'Modal damping ζ', unit: '-', min: 0, max: 0.1, step: 0.001,
        help: 'Structural damping ratio of every flexible mode' },
    ],
  },
  {
    title: 'Sensors',
    controls: [
      { path: 'sensors.encoder_resolution', label: 'Encoder resolution', unit: 'rad', min: 0, max: 0.002, step: 0.00001,
        help: 'Hub angle quantisation step (0 = perfect)' },
      { path: 'sensors.torque_noise', label: 'Torque noise σ', unit: 'N m', min: 0, max: 0.02, step: 0.0001,
        help: 'Strain-gauge noise standard deviation' },
    ],
  },
  {
    title: 'Reference & timing',
    controls: [
      { path: 'reference.moves.0.to', label: 'Target angle', unit: 'rad', min: -3, max: 3, step: 0.05,
        help: 'Where the tip goes (rest-to-rest 9th-order move)' },
      { path: 'reference.moves.0.duration', label: 'Move duration', unit: 's', min: 0.05, max: 3, step: 0.05,
        help: 'Duration T of the move' },
      { path: 'duration', label: 'Simulated time', unit: 's', min: 0.5, max: 10, step: 0.1,
        help: 'Length of the run' },
      { path: 'sample_time', label: 'Sample time Ts', unit: 's', min: 0.0005, max: 0.01, step: 0.0001,
        help: 'Control period of both discrete loops' },
    ],
  },
];

export const CONTROLS = CONTROL_GROUPS.flatMap((g) => g.controls);
export const NUMERIC_PATHS = CONTROLS.map((c) => c.path);
export const CHOICE_PATHS = ['controller.discretization', 'controller.anti_windup'];
/** The adaptive controller's toggle and settings (SPEC 9; their controls: adaptiveview.js). */
export const ADAPTIVE_PATHS = ['controller.adaptive.enabled', 'controller.adaptive.threshold', 'controller.adaptive.min_window',
  'controller.adaptive.max_window', 'controller.adaptive.blend', 'controller.adaptive.min_tip_mass', 'controller.adaptive.max_tip_mass'];
/** Every scenario path the page controls (encoded in the shareable URL). */
export const ALL_PATHS = [...NUMERIC_PATHS, ...CHOICE_PATHS, ...ADAPTIVE_PATHS];
export const DISCRETIZATIONS = ['tustin', 'zoh', 'foh', 'backward_diff', 'euler'];

/** Number of decimals a step needs (0.0001 -> 4). */
export function stepDecimals(step) {
  const s = String(step);
  if (s.includes('e-')) return Number(s.split('e-')[1]);
  const dot = s.indexOf('.');
  return dot < 0 ? 0 : s.length - dot - 1;
}

/** Apply API bounds ({gt, ge, lt, le}) to a value: true when it is acceptable. */
export function withinBounds(value, b) {
  if (typeof value !== 'number' || !Number.isFinite(value)) return false;
  if (!b) return true;
  if (b.gt != null && !(value > b.gt)) return false;
  if (b.ge != null && !(value >= b.ge)) return false;
  if (b.lt != null && !(value < b.lt)) return false;
  if (b.le != null && !(value <= b.le)) return false;
  return true;
}
