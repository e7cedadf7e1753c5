import { describe, it, expect } from 'vitest';
import { OFFLINE_AFTER, changedPaths, connState, metricsNote, plotMark, scenarioKey, statusView, sweepKey } from '../src/livestate.js';

describe('status line', () => {
  it('names the connection state from the stream and its failures', () => {
    expect(connState('connecting', 0, { everOpen: false })).toBe('connecting');
    expect(connState('open', 0)).toBe('connected');
    expect(connState('closed', 1)).toBe('reconnecting');
    expect(connState('connecting', OFFLINE_AFTER - 1)).toBe('reconnecting');
    expect(connState('connecting', OFFLINE_AFTER)).toBe('offline');
    expect(connState('closed', 1, { everOpen: false })).toBe('reconnecting'); // down at the first load
  });

  it('never shows a good (green) kind unless connected, and always says it in words', () => {
    const runs = [null, { kind: 'ok', text: 'run 3: 1501 samples · 40 ms' }, { kind: 'running', text: 'run 4: computing…' }, { kind: 'error', text: 'run 5: rejected' }];
    for (const conn of ['connecting', 'reconnecting', 'offline']) {
      for (const r of runs) {
        const v = statusView(conn, r);
        expect(v.kind).not.toBe('ok');
        expect(v.kind).not.toBe('running'); // offline, nothing is "running"
        expect(v.text).toMatch(conn === 'offline' ? /^offline/ : conn === 'reconnecting' ? /^reconnecting/ : /^connecting/);
      }
    }
    expect(statusView('connected', null)).toEqual({ kind: 'ok', text: 'connected' });
    expect(statusView('connected', runs[1])).toEqual({ kind: 'ok', text: 'connected · run 3: 1501 samples · 40 ms' });
    expect(statusView('connected', runs[2]).kind).toBe('running');
    expect(statusView('connected', runs[3])).toEqual({ kind: 'error', text: 'connected · run 5: rejected' });
  });
});

describe('plot marks', () => {
  const a = scenarioKey({ controller: { outer_pole: 12 } });
  const b = scenarioKey({ controller: { outer_pole: 15 } });
  const base = { online: true, hasRun: true, shownKey: a, controlsKey: a, failed: null, inFlight: false };

  it('marks nothing when the shown run is the controls one, online', () => {
    expect(plotMark(base)).toEqual({ mark: null, text: '' });
    expect(metricsNote(plotMark(base))).toBe('');
  });

  it('marks offline first, saying whether the controls changed since', () => {
    const m = plotMark({ ...base, online: false });
    expect(m.mark).toBe('offline');
    expect(m.text).toMatch(/^Offline/);
    expect(plotMark({ ...base, online: false, controlsKey: b }).text).toMatch(/before your latest changes/);
    expect(plotMark({ ...base, online: false, hasRun: false }).mark).toBe('offline');
    expect(metricsNote(m)).toMatch(/^Offline/);
  });

  it('marks stale when the controls moved on: on its way, or rejected with the field', () => {
    expect(plotMark({ ...base, controlsKey: b, inFlight: true }).text).toMatch(/on its way/);
    const r = plotMark({ ...base, controlsKey: b, failed: 'disturbances.0.start' });
    expect(r.mark).toBe('stale');
    expect(r.text).toContain('rejected (disturbances.0.start)');
    expect(metricsNote(r)).toMatch(/^Stale/);
  });
});

describe('sweep staleness', () => {
  const sc = { controller: { outer_pole: 12, design_tip_mass: 0.03 }, plant: { tip_mass: 0.03, length: 0.5 } };

  it('ignores the swept field and sees every other change', () => {
    const moved = { ...sc, plant: { ...sc.plant, tip_mass: 0.08 } };
    expect(sweepKey(moved)).toBe(sweepKey(sc));
    const other = { ...sc, controller: { ...sc.controller, outer_pole: 15 } };
    expect(sweepKey(other)).not.toBe(sweepKey(sc));
    expect(sweepKey(null)).toBe('');
    expect(sc.plant.tip_mass).toBe(0.03); // the scenario itself is left alone
  });

  it('lists the changed fields by path', () => {
    const other = { ...sc, controller: { ...sc.controller, outer_pole: 15 }, plant: { ...sc.plant, length: 0.6 } };
    expect(changedPaths(sc, other).sort()).toEqual(['controller.outer_pole', 'plant.length']);
    expect(changedPaths(sc, sc)).toEqual([]);
    expect(changedPaths({ a: [1, 2] }, { a: [1, 3] })).toEqual(['a']);
    expect(changedPaths({ a: 1 }, {})).toEqual(['a']);
  });
});
