// The residual bars of the player: per joint, q_des − q_ref as a fraction of its δ bound, coloured by group.

import { DEG, GROUP_COLORS } from './groups.js';

/** Draws `msg.q_des_minus_q_ref` (a streamed frame) into `canvas`; `sliderDelta` is the δ when the frame has none. */
export function drawResidualBars(canvas, msg, joints, sliderDelta) {
  const res = msg.q_des_minus_q_ref;
  if (!Array.isArray(res)) return;
  const dpr = window.devicePixelRatio || 1;
  const w = Math.round(canvas.clientWidth * dpr);
  const h = Math.round(canvas.clientHeight * dpr);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, w, h);
  const d = msg.delta && !Array.isArray(msg.delta) ? msg.delta : sliderDelta;
  const mid = h / 2;
  const amp = h / 2 - 4 * dpr;
  g.strokeStyle = '#9aa5b1';
  g.setLineDash([3 * dpr, 3 * dpr]);
  g.beginPath();
  g.moveTo(0, mid - amp); g.lineTo(w, mid - amp); g.moveTo(0, mid + amp); g.lineTo(w, mid + amp);
  g.stroke();
  g.setLineDash([]);
  const n = res.length;
  const bw = w / Math.max(1, n);
  for (let i = 0; i < n; i++) {
    const group = joints[i]?.group ?? 'legs';
    const deg = Array.isArray(msg.delta) ? msg.delta[i] / DEG : d[`${group}_deg`];
    // unbounded (null): drawn against 90° so the bars stay comparable
    const bound = (deg === null || deg === undefined || !Number.isFinite(deg) ? 90 : deg) * DEG;
    const frac = bound > 0 ? Math.max(-1.05, Math.min(1.05, res[i] / bound)) : 0;
    g.fillStyle = GROUP_COLORS[group] ?? '#666';
    const y = frac >= 0 ? mid - frac * amp : mid;
    g.fillRect(i * bw + bw * 0.15, y, bw * 0.7, Math.max(1, Math.abs(frac) * amp));
  }
  g.fillStyle = '#5b6775';
  g.font = `${10 * dpr}px system-ui`;
  g.fillText('q_des − q_ref / δ per joint (±1 = bound)', 4 * dpr, 11 * dpr);
}
