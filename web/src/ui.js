// Small DOM helpers shared by the panels: element creation, number formatting, toasts.

export const $ = (sel, root = document) => root.querySelector(sel);
export const $$ = (sel, root = document) => [...root.querySelectorAll(sel)];

/** `el('div', {class: 'x', onclick}, child, 'text')`: attributes starting with `on` become listeners. */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on') && typeof v === 'function') node.addEventListener(k.slice(2), v);
    else if (k === 'dataset') Object.assign(node.dataset, v);
    else if (v === true) node.setAttribute(k, '');
    else node.setAttribute(k, String(v));
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

/** A number with a fixed number of decimals, or '–' when missing. */
export function fmt(x, digits = 3, unit = '') {
  if (x === undefined || x === null || Number.isNaN(x)) return '–';
  if (typeof x === 'boolean') return x ? 'yes' : 'no';
  if (typeof x !== 'number') return String(x);
  return `${x.toFixed(digits)}${unit}`;
}

export function fmtPercent(x, digits = 1) {
  return typeof x === 'number' ? `${(x * 100).toFixed(digits)} %` : fmt(x);
}

export function fmtDuration(s) {
  if (typeof s !== 'number') return '–';
  if (s < 60) return `${s.toFixed(1)} s`;
  return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
}

export function fmtCount(n) {
  if (typeof n !== 'number') return '–';
  if (n >= 1e6) return `${(n / 1e6).toFixed(2)} M`;
  if (n >= 1e4) return `${(n / 1e3).toFixed(1)} k`;
  return String(n);
}

export function fmtBytes(n) {
  if (n >= 1e6) return `${(n / 1e6).toFixed(1)} MB`;
  if (n >= 1e3) return `${(n / 1e3).toFixed(0)} kB`;
  return `${n} bytes`;
}

/** A metric value formatted by what its name says it is (`*_rate` percent, `*_m` metres, `*_deg` degrees). */
export function fmtMetric(name, v) {
  if (typeof v !== 'number') return fmt(v);
  if (/rate$|^living$|^success$/.test(name)) return fmtPercent(v);
  if (/_m$/.test(name)) return `${v.toFixed(3)} m`;
  if (/_deg$/.test(name)) return `${v.toFixed(2)}°`;
  if (Number.isInteger(v)) return String(v);
  return v.toPrecision(4);
}

/** A short message in the corner; `kind` is info, ok or error. Errors stay longer. */
export function toast(message, kind = 'info') {
  const box = document.getElementById('toasts');
  const node = el('div', { class: `toast toast-${kind}`, role: kind === 'error' ? 'alert' : 'status' }, message);
  box.append(node);
  setTimeout(() => node.remove(), kind === 'error' ? 9000 : 4000);
}

/** Runs `fn` at most once per `ms`, always with the latest arguments (the last call is never lost). */
export function throttle(fn, ms) {
  let last = 0;
  let timer = null;
  let pending = null;
  return (...args) => {
    pending = args;
    const wait = last + ms - performance.now();
    if (wait <= 0) {
      last = performance.now();
      fn(...pending);
    } else if (!timer) {
      timer = setTimeout(() => {
        timer = null;
        last = performance.now();
        fn(...pending);
      }, wait);
    }
  };
}

export function debounce(fn, ms) {
  let timer = null;
  return (...args) => {
    clearTimeout(timer);
    timer = setTimeout(() => fn(...args), ms);
  };
}
