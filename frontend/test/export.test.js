import { describe, it, expect } from 'vitest';
import { fetchExport, filenameFrom } from '../src/export.js';

describe('filenameFrom', () => {
  it('takes the quoted or bare file name of a Content-Disposition header', () => {
    expect(filenameFrom('attachment; filename="flexarm_controller_c_a12_p110_m0.03_2ms.zip"'))
      .toBe('flexarm_controller_c_a12_p110_m0.03_2ms.zip');
    expect(filenameFrom('attachment; filename=x.zip')).toBe('x.zip');
  });
  it('falls back on a missing header or a name with a path in it', () => {
    expect(filenameFrom(null)).toBe('flexarm_controller.zip');
    expect(filenameFrom('attachment; filename="../../etc/passwd"')).toBe('flexarm_controller.zip');
    expect(filenameFrom("attachment; filename*=UTF-8''%E0%A4%A")).toBe('flexarm_controller.zip');
  });
});

function fakeFetch(status, body, headers = {}) {
  const calls = [];
  const impl = async (url, init) => {
    calls.push({ url, init });
    return {
      ok: status < 400,
      status,
      headers: { get: (k) => headers[k.toLowerCase()] ?? null },
      json: async () => body,
      blob: async () => new Blob([body]),
    };
  };
  return { impl, calls };
}

describe('fetchExport', () => {
  it('posts the scenario as JSON with the language in the query', async () => {
    const f = fakeFetch(200, 'PK', { 'content-disposition': 'attachment; filename="a.zip"' });
    const out = await fetchExport({ plant: { tip_mass: 0.06 } }, 'python', f.impl);
    expect(out.filename).toBe('a.zip');
    expect(f.calls[0].url).toBe('/api/v1/export?lang=python');
    expect(f.calls[0].init.method).toBe('POST');
    expect(JSON.parse(f.calls[0].init.body)).toEqual({ plant: { tip_mass: 0.06 } });
  });
  it('turns a 4xx into an error naming the field', async () => {
    const f = fakeFetch(422, { detail: 'plant.tip_mass: must be >= 0.0001', field: 'plant.tip_mass' });
    await expect(fetchExport({}, 'c', f.impl)).rejects.toMatchObject({ status: 422, field: 'plant.tip_mass' });
  });
  it("passes the server's refusal of a language on, naming lang", async () => {
    const f = fakeFetch(422, { detail: "lang: Input should be 'c' or 'python'", field: 'lang' });
    await expect(fetchExport({}, 'rust', f.impl)).rejects.toMatchObject({ field: 'lang' });
    expect(f.calls[0].url).toBe('/api/v1/export?lang=rust');
  });
});
