// REST calls to the flexarm API (same origin).

export class ApiError extends Error {
  constructor(status, detail, field = null) {
    super(detail);
    this.status = status;
    this.field = field;
  }
}

/** Pull a readable message and a field path out of an error body (FastAPI or our own). */
export function errorDetail(body, status) {
  if (!body) return { detail: `HTTP ${status}`, field: null };
  if (typeof body.detail === 'string') return { detail: body.detail, field: body.field ?? null };
  if (Array.isArray(body.detail) && body.detail.length) {
    const e = body.detail[0];
    const loc = Array.isArray(e.loc) ? e.loc.filter((p) => p !== 'body').join('.') : null;
    return { detail: `${loc ? loc + ': ' : ''}${e.msg ?? JSON.stringify(e)}`, field: loc || null };
  }
  if (body.detail && typeof body.detail === 'object') {
    return { detail: body.detail.message ?? body.detail.detail ?? JSON.stringify(body.detail), field: body.detail.field ?? null };
  }
  return { detail: JSON.stringify(body), field: null };
}

/**
 * One JSON request to the API; throws ApiError (status, detail, field) on a non-2xx answer.
 * @param {string} path
 * @param {{method?: string, body?: unknown, signal?: AbortSignal}} [options]
 * @returns {Promise<any>} the decoded JSON body
 */
export async function api(path, { method = 'GET', body, signal } = {}) {
  const init = { method, signal, headers: {} };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  const res = await fetch(path, init);
  let data = null;
  const text = await res.text();
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      data = text;
    }
  }
  if (!res.ok) {
    const { detail, field } = errorDetail(typeof data === 'object' ? data : { detail: String(data) }, res.status);
    throw new ApiError(res.status, detail, field);
  }
  return data;
}

export const isAbort = (e) => e && (e.name === 'AbortError' || e.code === 20);
