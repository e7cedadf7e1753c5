// Dashboard state: the controls' values, the latest run, and the objects built at boot.

import { ALL_PATHS } from './controls.js';
import { DEFAULT_SCENARIO, buildScenario, clone, valuesFromScenario } from './scenario.js';

export const state = {
  preset: 'paper',
  base: clone(DEFAULT_SCENARIO), // the preset's scenario; controls are written over it
  values: valuesFromScenario(DEFAULT_SCENARIO, ALL_PATHS),
  lockMass: false,
  realtime: false,
  exercise: null, // id of the exercise being worked on (exercise.js), null in free play
};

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
  cursorStart: null,
  cursorEnd: 0,
};

/** What boot() builds or fetches, shared by the modules (assigned once, read everywhere). */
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
