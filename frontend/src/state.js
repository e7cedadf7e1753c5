// Dashboard state: the controls' values, the latest run, and the objects built at boot.

import { ALL_PATHS } from './controls.js';
import { DEFAULT_SCENARIO, buildScenario, clone, valuesFromScenario } from './scenario.js';

/**
 * What the controls say: the preset, its scenario (`base`), the controls' values by field path.
 * @typedef {{preset: string, base: Record<string, any>, values: Record<string, any>,
 *   lockMass: boolean, realtime: boolean, exercise: string | null}} DashState
 */

/** @type {DashState} */
export const state = {
  preset: 'paper',
  base: clone(DEFAULT_SCENARIO), // the preset's scenario; controls are written over it
  values: valuesFromScenario(DEFAULT_SCENARIO, ALL_PATHS),
  lockMass: false,
  realtime: false,
  exercise: null, // id of the exercise being worked on (exercise.js), null in free play
};

/**
 * The latest run and what is drawn beside it.
 * @typedef {object} RunState
 * @property {number} seq runs sent by this tab
 * @property {string | null} latestId id of the latest run sent (frames of others are dropped)
 * @property {Record<string, any> | null} latestScenario
 * @property {number} sentAt performance.now() when it was sent
 * @property {import('./runbuffer.js').RunBuffer | null} current
 * @property {{key: string, buf: import('./runbuffer.js').RunBuffer} | null} ideal
 * @property {AbortController | null} idealAbort
 * @property {string | null} idealPending
 * @property {import('./runbuffer.js').RunBuffer | null} baseline
 * @property {{metrics: Record<string, any>, scenario: object} | null} shown
 * @property {string | null} failed the field (or 'error') that got the latest run rejected
 * @property {number | null} cursorStart
 * @property {number} cursorEnd
 */

/** @type {RunState} */
export const run = {
  seq: 0,
  latestId: null,
  latestScenario: null,
  sentAt: 0,
  current: null, // RunBuffer of the latest run
  ideal: null, // {key, buf}
  idealAbort: null,
  idealPending: null, // key of the ideal run being fetched
  baseline: null, // RunBuffer snapshot
  shown: null, // {metrics, scenario} of the run whose numbers are on screen
  failed: null, // why the latest run was rejected (its field), null once a run starts
  cursorStart: null,
  cursorEnd: 0,
};

/** What boot() builds or fetches, shared by the modules (assigned once, read everywhere). */
/**
 * @typedef {object} Ctx
 * @property {{name: string, title?: string, description?: string, scenario: object}[]} presets
 * @property {Record<string, {path?: string, gt?: number, ge?: number, lt?: number, le?: number,
 *   doc?: string, unit?: string}>} fieldBounds
 * @property {import('./stream.js').Stream | null} stream
 * @property {string | null} tabId
 * @property {import('./plots.js').TimePlots | null} plots
 * @property {import('./analysis.js').AnalysisView | null} analysis
 * @property {'connecting' | 'open' | 'closed'} connState
 * @property {(() => void)[]} syncHooks run at the end of every syncControls (exercise locks)
 */

/** @type {Ctx} */
export const ctx = {
  presets: [],
  fieldBounds: {}, // path -> {gt, ge, lt, le} from GET /api/v1/fields
  stream: null, // Stream to /api/v1/stream
  tabId: null,
  plots: null, // TimePlots
  analysis: null, // AnalysisView
  connState: 'connecting',
  syncHooks: [], // run after every syncControls (exercise.js re-applies its locks)
};

export function scenario() {
  return buildScenario(state.base, state.values, { lockMass: state.lockMass });
}
