// flexarm dashboard: controls -> websocket run stream -> live plots, metrics, 3D view.
// This module only boots; the dashboard's parts live in (one concern each):
//   state.js        the controls' values, the latest run, what boot builds (ctx)
//   controlpanel.js sliders, number fields, API bounds, presets
//   runcontrol.js   runs over the stream, frames into the plots, ideal overlay, cursor
//   panels.js       metrics, warnings, design, baseline, view tabs
//   sharing.js      URL state, share link, CSV/JSON export
//   status.js       status line, error banner, toasts
//   viewerpanel.js  the embedded 3D view and its frame-rate cap
//   tabid.js        this tab's id;  testhooks.js every window.__* hook the tests read
//   adaptiveview.js adaptive GPI: toggle, estimate plot, fixed-vs-adaptive compare (adaptive.js)

import 'uplot/dist/uPlot.min.css';
import './style.css';
import { $, $$ } from './dom.js';
import { AnalysisView } from './analysis.js';
import { decorateMetricRows } from './metrichelp.js';
import { Stream, streamUrl } from './stream.js';
import { TimePlots } from './plots.js';
import { api } from './api.js';
import { applyFieldBounds, applyPreset, buildControls, fillPresets, syncControls } from './controlpanel.js';
import { buildDisturbances } from './disturbances.js';
import { buildMetricRows, clearBaseline, installTabKeys, pin, showView } from './panels.js';
import { ctx, run, scenario, state } from './state.js';
import { exportCsv, exportJson, installImport, loadVersion, restoreFromUrl, share, shareUrl } from './sharing.js';
import { mountGuide } from './guide.js';
import { mountTraceToggle } from './compare.js';
import { frameHold, installFrameHold } from './interaction.js';
import { exposeState, noteTabId } from './testhooks.js';
import { mountViewer, viewer } from './viewerpanel.js';
import { showError, toast } from './status.js';
import { describeCursor, onConnection, onCursorTime, onFrame, scheduleRun } from './runcontrol.js';
import { installPlotCursor } from './plotcursor.js';
import { uniqueTabId } from './tabid.js';
import { initExercises } from './exercise.js';
import { initDesigns } from './exercisedesigns.js';
import { initReport } from './exercisereport.js';
import { installProjector, scalePlotLines } from './projector.js';
import './export.js'; // the "Export controller" button (wires itself to the controls' scenario)
import { installAdaptive, onAdaptiveFrame } from './adaptiveview.js';

/** Set several controls at once (the pole map's click) and run. */
function setControlValues(values) {
  Object.assign(state.values, values);
  syncControls();
  scheduleRun();
}

async function boot() {
  buildControls();
  buildDisturbances();
  buildMetricRows();
  decorateMetricRows();
  ctx.plots = new TimePlots($('#plots'));
  ctx.plots.showSource('base', false);
  mountTraceToggle($('#plots'), () => ctx.plots.redraw());
  mountGuide($('main'));
  loadVersion();
  installPlotCursor(ctx.plots, { onTime: onCursorTime, describe: describeCursor }); // the 3D arm follows
  ctx.analysis = new AnalysisView($('[data-panel="analysis"]'), { getScenario: () => run.current?.scenario ?? scenario(), setValues: setControlValues });

  const [{ id }, presetResp, fieldResp] = await Promise.all([
    uniqueTabId(),
    api('/api/v1/presets').catch(() => null),
    api('/api/v1/fields').catch(() => null),
  ]);
  ctx.tabId = id;
  noteTabId(ctx.tabId);
  ctx.presets = presetResp?.presets ?? [];
  fillPresets();
  applyFieldBounds(fieldResp?.fields);
  installAdaptive(); // adaptive GPI: toggle + settings, estimate plot, fixed-vs-adaptive view
  restoreFromUrl();
  await initExercises(); // lab sessions: exercise panel (?exercise=id), saved designs, print, projector
  initDesigns();
  installLabActions();

  mountViewer($('#viewer'), ctx.tabId);
  installFrameHold(/** @type {HTMLIFrameElement} */ (/** @type {unknown} */ ($('#viewer'))), $('.sidebar')); // the plots first while a control moves
  ctx.stream = new Stream(streamUrl(location, ctx.tabId), { onMessage: (m) => { onFrame(m); onAdaptiveFrame(m); }, onStatus: onConnection });

  $$('[data-view]').forEach((b) => b.addEventListener('click', () => showView(b.dataset.view)));
  installTabKeys($('[role=tablist]'));
  $('[data-action="reset"]').addEventListener('click', () => {
    state.lockMass = false;
    applyPreset('paper');
    scheduleRun();
  });
  $('[data-action="pin"]').addEventListener('click', pin);
  $('[data-action="clear-baseline"]').addEventListener('click', clearBaseline);
  $('[data-action="csv"]').addEventListener('click', exportCsv);
  $('[data-action="json"]').addEventListener('click', exportJson);
  $('[data-action="share"]').addEventListener('click', share);
  installImport($('[data-action="import"]'), $('[name="import_run"]'), scheduleRun);
  $('[data-action="viewer-size"]').addEventListener('click', () => $('.viewer').classList.toggle('big'));
  $('[data-action="replay"]').addEventListener('click', () => {
    if (!ctx.stream.send({ type: 'replay' })) toast('Not connected');
  });

  exposeState({
    state,
    run,
    scenario,
    shareUrl,
    plots: ctx.plots,
    analysis: ctx.analysis,
    viewer,
    frameHold,
    get tabId() {
      return ctx.tabId;
    },
    get conn() {
      return ctx.connState;
    },
  });
  scheduleRun();
}
function installLabActions() {
  const actions = $('.actions');
  const proj = document.createElement('button');
  proj.type = 'button';
  proj.dataset.action = 'projector';
  proj.textContent = 'Projector';
  actions.prepend(initReport(), proj);
  installProjector(proj, {
    onChange: (on) => {
      scalePlotLines(ctx.plots.plots.map((p) => p.u), on);
      ctx.plots.resize();
    },
  });
}

boot().catch((e) => {
  showError(`The dashboard failed to start: ${e.message}`);
});
