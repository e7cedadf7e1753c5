import { describe, expect, it } from 'vitest';
import { ApiError } from '../src/api.js';
import { linspace, submitSweep, sweepStateText } from '../src/sweep.js';

function scripted(answers) {
  const calls = [];
  const post = async (body) => {
    calls.push(body);
    const a = answers.shift();
    if (a instanceof Error) throw a;
    return a;
  };
  return { post, calls };
}

describe('submitSweep', () => {
  it('retries 429 and 503 with a visible, growing wait, then returns the job', async () => {
    const { post, calls } = scripted([
      new ApiError(429, 'jobs: 2 jobs of this client queued or running'),
      new ApiError(503, 'server: busy'),
      new TypeError('Failed to fetch'),
      { id: 'j1', total: 29 },
    ]);
    const states = [];
    const waits = [];
    const job = await submitSweep(post, { sweep: {} }, {
      onState: (s) => states.push({ ...s, text: sweepStateText(s) }),
      sleep: async (ms) => { waits.push(ms); },
      random: () => 0.5, // no jitter: 1x the backoff
      baseMs: 500,
    });
    expect(job).toEqual({ id: 'j1', total: 29 });
    expect(calls.length).toBe(4);
    expect(waits).toEqual([500, 1000, 2000]);
    const retrying = states.filter((s) => s.state === 'retrying');
    expect(retrying.map((s) => s.attempt)).toEqual([1, 2, 3]);
    expect(retrying[0].text).toBe('server busy, retrying in 0.5 s (try 1)');
    expect(retrying[0].detail).toMatch(/jobs of this client/);
    expect(states.at(-1).state).toBe('queued');
    expect(states.at(-1).text).toBe('queued…');
  });

  it('jitters the waits so that a class does not retry in lockstep, capped', async () => {
    const waitsOf = async (r) => {
      const errs = Array.from({ length: 8 }, () => new ApiError(429, 'busy'));
      const { post } = scripted([...errs, { id: 'x', total: 1 }]);
      const waits = [];
      await submitSweep(post, {}, { sleep: async (ms) => { waits.push(ms); }, random: () => r, capMs: 4000 });
      return waits;
    };
    const lo = await waitsOf(0);
    const hi = await waitsOf(0.999);
    expect(lo[0]).toBe(250);
    expect(hi[0]).toBe(750);
    expect(Math.max(...hi)).toBeLessThanOrEqual(6000); // cap 4 s x 1.5
    expect(lo.at(-1)).toBe(2000); // cap 4 s x 0.5
  });

  it('throws a field error at once, and gives up after maxAttempts', async () => {
    const bad = new ApiError(422, 'sweep.plant.tip_mass.0: must be > 0', 'sweep.plant.tip_mass.0');
    const { post, calls } = scripted([bad]);
    await expect(submitSweep(post, {}, { sleep: async () => {} })).rejects.toBe(bad);
    expect(calls.length).toBe(1);
    const many = scripted(Array.from({ length: 5 }, () => new ApiError(429, 'busy')));
    await expect(submitSweep(many.post, {}, { sleep: async () => {}, maxAttempts: 3 })).rejects.toHaveProperty('status', 429);
    expect(many.calls.length).toBe(3);
  });

  it('stops when the page cancels while waiting', async () => {
    let cancelled = false;
    const { post, calls } = scripted([new ApiError(429, 'busy'), { id: 'late', total: 1 }]);
    const job = await submitSweep(post, {}, { sleep: async () => { cancelled = true; }, isCancelled: () => cancelled });
    expect(job).toBeNull();
    expect(calls.length).toBe(1);
  });
});

describe('linspace', () => {
  it('spans the range evenly', () => {
    expect(linspace(0.01, 0.15, 29)[28]).toBe(0.15);
    expect(linspace(1, 2, 3)).toEqual([1, 1.5, 2]);
  });
});

describe('a kept sweep beside the current one', () => {
  it('puts both on the union of their swept values, null where a sweep has no run', async () => {
    const { mergeSweeps } = await import('../src/sweep.js');
    const cur = { x: [0.01, 0.02, 0.03], line: [1, 2, 3], stable: [1, 2, null], unstable: [null, null, 3] };
    const kept = { x: [0.02, 0.04], line: [20, 40] };
    const m = mergeSweeps(cur, kept);
    expect(m.x).toEqual([0.01, 0.02, 0.03, 0.04]);
    expect(m.line).toEqual([1, 2, 3, null]);
    expect(m.stable).toEqual([1, 2, null, null]);
    expect(m.unstable).toEqual([null, null, 3, null]);
    expect(m.kept).toEqual([null, 20, null, 40]);
    const alone = mergeSweeps(cur, null);
    expect(alone.x).toEqual(cur.x);
    expect(alone.kept).toEqual([null, null, null]);
  });
});
