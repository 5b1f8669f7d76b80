// The ictrl HTTP/WebSocket API (docs/API.md): JSON requests, the error format, WebSocket URLs, and whether the
// server can be reached at all.

/** An API call that failed: `status` 0 means the server could not be reached. */
export class ApiError extends Error {
  constructor(status, kind, detail, path) {
    super(status === 0 ? detail : `${detail} (${status} ${kind})`);
    this.status = status;
    this.kind = kind;
    this.detail = detail;
    this.path = path;
  }
}

/**
 * Server reachability. Any request that fails on the network marks the server down and starts a probe every
 * `PROBE_MS` until it answers again; listeners get a `change` event either way.
 */
class Connection extends EventTarget {
  static PROBE_MS = 3000;
  up = null; // null until the first answer
  #probe = null;

  markUp() {
    if (this.#probe) { clearTimeout(this.#probe); this.#probe = null; }
    if (this.up !== true) { this.up = true; this.dispatchEvent(new Event('change')); }
  }

  markDown() {
    if (this.up !== false) { this.up = false; this.dispatchEvent(new Event('change')); }
    if (!this.#probe) this.#scheduleProbe();
  }

  #scheduleProbe() {
    this.#probe = setTimeout(async () => {
      this.#probe = null;
      try {
        const res = await fetch('/api/robots', { cache: 'no-store' });
        if (res.ok) return this.markUp();
      } catch { /* still down */ }
      this.#scheduleProbe();
    }, Connection.PROBE_MS);
  }
}

export const connection = new Connection();

/**
 * One JSON request. Resolves to the parsed body (null for 202/204 without a body); rejects with an ApiError
 * carrying the server's `{error, detail}`.
 */
export async function api(path, { method = 'GET', body, signal } = {}) {
  let res;
  try {
    res = await fetch(path, {
      method,
      signal,
      headers: body === undefined ? {} : { 'content-type': 'application/json' },
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (e) {
    if (e.name === 'AbortError') throw e;
    connection.markDown();
    throw new ApiError(0, 'unreachable', `the ictrl server does not answer (${method} ${path})`, path);
  }
  connection.markUp();
  const text = await res.text();
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = null; }
  }
  if (!res.ok) {
    const kind = data?.error ?? `http_${res.status}`;
    const detail = data?.detail ?? (text.slice(0, 200) || res.statusText);
    throw new ApiError(res.status, kind, detail, path);
  }
  return data;
}

/** A binary download as a Blob (e.g. a .rrd recording). */
export async function apiBlob(path) {
  let res;
  try {
    res = await fetch(path, { cache: 'no-store' });
  } catch {
    connection.markDown();
    throw new ApiError(0, 'unreachable', `the ictrl server does not answer (GET ${path})`, path);
  }
  connection.markUp();
  if (!res.ok) {
    const text = await res.text();
    let data = null;
    try { data = JSON.parse(text); } catch { /* not JSON */ }
    throw new ApiError(res.status, data?.error ?? `http_${res.status}`, data?.detail ?? res.statusText, path);
  }
  return res.blob();
}

/** The ws:// (or wss://) URL of an API path on this page's server. */
export function wsUrl(path) {
  const url = new URL(path, location.href);
  url.protocol = url.protocol === 'https:' ? 'wss:' : 'ws:';
  return url.href;
}

/** Percent-encodes one path segment (ids are `[A-Za-z0-9_.-]`, so this is a safeguard). */
export const seg = (s) => encodeURIComponent(String(s));

export const robotsApi = {
  list: () => api('/api/robots'),
  get: (name) => api(`/api/robots/${seg(name)}`),
};

export const motionsApi = {
  list: ({ search, category } = {}) => {
    const q = new URLSearchParams();
    if (search) q.set('search', search);
    if (category) q.set('category', category);
    const qs = q.toString();
    return api(`/api/motions${qs ? `?${qs}` : ''}`);
  },
  get: (id) => api(`/api/motions/${seg(id)}`),
  human: (id, fps = 30) => api(`/api/motions/${seg(id)}/human?fps=${fps}`),
  /** The retargeting quality of a clip on a robot (retargets on first use). */
  report: (robot, id) => api(`/api/references/${seg(robot)}/${seg(id)}/report`),
  remove: (id) => api(`/api/motions/${seg(id)}`, { method: 'DELETE' }),
  /**
   * Uploads a BVH file as a user motion; `onProgress(fraction)` follows the upload. Resolves to `{motion,
   * import}`; rejects with an ApiError carrying the server's message (a parse error names the line).
   */
  add: (file, { text, category } = {}, onProgress = () => {}) => new Promise((resolve, reject) => {
    const q = new URLSearchParams({ file_name: file.name });
    if (text) q.set('text', text);
    if (category) q.set('category', category);
    const path = `/api/motions?${q}`;
    const xhr = new XMLHttpRequest();
    xhr.open('POST', path);
    xhr.setRequestHeader('content-type', 'application/octet-stream');
    xhr.upload.onprogress = (e) => { if (e.lengthComputable) onProgress(e.loaded / e.total); };
    xhr.onerror = () => {
      connection.markDown();
      reject(new ApiError(0, 'unreachable', `the ictrl server does not answer (POST ${path})`, path));
    };
    xhr.onload = () => {
      connection.markUp();
      let data = null;
      try { data = JSON.parse(xhr.responseText); } catch { data = null; }
      if (xhr.status >= 200 && xhr.status < 300) return resolve(data);
      reject(new ApiError(xhr.status, data?.error ?? `http_${xhr.status}`, data?.detail ?? xhr.statusText, path));
    };
    xhr.send(file);
  }),
};

export const checkpointsApi = {
  list: () => api('/api/checkpoints'),
  get: (id) => api(`/api/checkpoints/${seg(id)}`),
  remove: (id) => api(`/api/checkpoints/${seg(id)}`, { method: 'DELETE' }),
};

export const jobsApi = {
  create: (spec) => api('/api/jobs', { method: 'POST', body: spec }),
  list: () => api('/api/jobs'),
  get: (id) => api(`/api/jobs/${seg(id)}`),
  metrics: (id) => api(`/api/jobs/${seg(id)}/metrics`),
  cancel: (id) => api(`/api/jobs/${seg(id)}/cancel`, { method: 'POST' }),
  eventsUrl: (id) => wsUrl(`/api/jobs/${seg(id)}/events`),
};

export const rolloutsApi = {
  create: (spec) => api('/api/rollouts', { method: 'POST', body: spec }),
  get: (id) => api(`/api/rollouts/${seg(id)}`),
  recording: (id) => apiBlob(`/api/rollouts/${seg(id)}/recording.rrd`),
  wsUrl: (id) => wsUrl(`/api/rollouts/${seg(id)}/ws`),
};
