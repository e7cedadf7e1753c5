// Decoder of the stream's binary chunk frames ("format": "binary"; layout in app/frames.py and
// the README): a 20-byte little-endian header, the run id as JSON, the signal names, zero
// padding to 8 bytes, then one float64 array per signal.

export const MAGIC = 'FXCH';
export const VERSION = 1;
export const DTYPE_FLOAT64 = 1;
const HEADER_BYTES = 20;
const LITTLE_ENDIAN_HOST = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;
const ascii = new TextDecoder('ascii');
const utf8 = new TextDecoder('utf-8');

/**
 * One binary frame -> a chunk shaped like the JSON one: {type: 'chunk', id, offset, t: Float64Array, ...}.
 * The arrays are views into `buf` when the host is little-endian (no copy); NaN marks a
 * non-finite sample (JSON sends null). Throws RangeError on a malformed frame.
 * @param {ArrayBuffer} buf
 */
export function decodeChunk(buf) {
  if (!(buf instanceof ArrayBuffer)) throw new RangeError('binary frame: expected an ArrayBuffer');
  if (buf.byteLength < HEADER_BYTES) throw new RangeError(`binary frame: ${buf.byteLength} bytes, header is ${HEADER_BYTES}`);
  const dv = new DataView(buf);
  const bytes = new Uint8Array(buf);
  const magic = ascii.decode(bytes.subarray(0, 4));
  if (magic !== MAGIC) throw new RangeError(`binary frame: bad magic ${JSON.stringify(magic)}`);
  const version = dv.getUint8(4);
  const dtype = dv.getUint8(5);
  if (version !== VERSION || dtype !== DTYPE_FLOAT64) throw new RangeError(`binary frame: version ${version} dtype ${dtype} not understood`);
  const nSignals = dv.getUint16(6, true);
  const offset = dv.getUint32(8, true);
  const n = dv.getUint32(12, true);
  const idLen = dv.getUint16(16, true);
  const namesLen = dv.getUint16(18, true);
  let pos = HEADER_BYTES;
  const id = JSON.parse(utf8.decode(bytes.subarray(pos, pos + idLen)));
  pos += idLen;
  const names = nSignals ? ascii.decode(bytes.subarray(pos, pos + namesLen)).split(',') : [];
  pos += namesLen;
  if (names.length !== nSignals) throw new RangeError(`binary frame: ${names.length} names for ${nSignals} signals`);
  pos += (8 - (pos % 8)) % 8;
  if (buf.byteLength !== pos + 8 * n * nSignals) {
    throw new RangeError(`binary frame: ${buf.byteLength} bytes, expected ${pos + 8 * n * nSignals}`);
  }
  const out = { type: 'chunk', id, offset };
  for (let s = 0; s < nSignals; s++) {
    const start = pos + 8 * n * s;
    if (LITTLE_ENDIAN_HOST) {
      out[names[s]] = new Float64Array(buf, start, n);
    } else {
      const a = new Float64Array(n);
      for (let i = 0; i < n; i++) a[i] = dv.getFloat64(start + 8 * i, true);
      out[names[s]] = a;
    }
  }
  return out;
}
