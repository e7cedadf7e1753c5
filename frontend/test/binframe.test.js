import { readFileSync } from 'node:fs';
import { describe, expect, it } from 'vitest';
import { decodeChunk } from '../src/binframe.js';
import { RunBuffer, SIGNALS } from '../src/runbuffer.js';

// Frames made by the Python encoder (app/frames.py), each with the JSON chunk it must equal;
// tests/app/test_frames.py checks this file is what the encoder makes today.
const fixture = JSON.parse(readFileSync(new URL('./fixtures/frames.json', import.meta.url), 'utf8'));
const SPECIAL = { NaN: NaN, Infinity: Infinity, '-Infinity': -Infinity, '-0': -0 };

function bytesOf(b64) {
  const raw = Buffer.from(b64, 'base64');
  // a fresh ArrayBuffer, as a websocket with binaryType 'arraybuffer' delivers it
  return raw.buffer.slice(raw.byteOffset, raw.byteOffset + raw.byteLength);
}

describe('decodeChunk', () => {
  it('decodes every Python frame to exactly the JSON chunk', () => {
    expect(fixture.chunks.length).toBeGreaterThan(2);
    for (const { binary, json } of fixture.chunks) {
      const c = decodeChunk(bytesOf(binary));
      expect(c.type).toBe('chunk');
      expect(c.id).toBe(json.id);
      expect(c.offset).toBe(json.offset);
      const names = Object.keys(json).filter((k) => Array.isArray(json[k]));
      expect(Object.keys(c).filter((k) => c[k] instanceof Float64Array)).toEqual(names);
      for (const name of names) {
        // JSON chunks carry null where a value is not finite (omega0_hat before identification)
        const want = json[name].map((v) => (v === null ? NaN : typeof v === 'string' ? SPECIAL[v] : v));
        expect(c[name]).toBeInstanceOf(Float64Array);
        expect(c[name].length).toBe(want.length);
        for (let i = 0; i < want.length; i++) expect(Object.is(c[name][i], want[i])).toBe(true);
      }
    }
  });

  it('a run assembled from binary chunks equals the one from JSON chunks', () => {
    const real = fixture.chunks.filter((c) => c.json.id === 'fx-1');
    const n = real.reduce((a, c) => a + c.json.t.length, 0);
    const a = new RunBuffer(n, 0.002);
    const b = new RunBuffer(n, 0.002);
    for (const c of real) {
      a.append(decodeChunk(bytesOf(c.binary)));
      b.append(c.json);
    }
    expect(a.complete && b.complete).toBe(true);
    expect(n).toBe(151);
    for (const s of SIGNALS) expect(Array.from(a.data[s])).toEqual(Array.from(b.data[s]));
  });

  it('refuses malformed frames', () => {
    const good = bytesOf(fixture.chunks[0].binary);
    const bad = new Uint8Array(good.slice(0));
    bad[0] = 0x58;
    expect(() => decodeChunk(bad.buffer)).toThrow(/magic/);
    expect(() => decodeChunk(good.slice(0, good.byteLength - 8))).toThrow(/bytes/);
    expect(() => decodeChunk(good.slice(0, 12))).toThrow(/header/);
    const v2 = new Uint8Array(good.slice(0));
    v2[4] = 2;
    expect(() => decodeChunk(v2.buffer)).toThrow(/version/);
  });
});
