// Joint sliders that pose the idle robot (no rollout playing).

import { el } from '../ui.js';
import { DEG, GROUP_COLORS } from './groups.js';

/** Fills `box` with one slider per joint of robot `d` (its limits, its default pose); `setIdleQ(q)` on change. */
export function buildPoseSliders(box, d, setIdleQ) {
  const q = [...(d.default_q_rad ?? d.joints.map(() => 0))];
  const rows = d.joints.map((j, i) => {
    const lo = Number.isFinite(j.lower_rad) ? j.lower_rad : -Math.PI;
    const hi = Number.isFinite(j.upper_rad) ? j.upper_rad : Math.PI;
    const input = el('input', {
      type: 'range', min: lo, max: hi, step: 0.01, value: q[i] ?? 0, 'aria-label': j.name, dataset: { joint: j.name },
    });
    const out = el('output', {}, `${((q[i] ?? 0) / DEG).toFixed(0)}°`);
    input.addEventListener('input', () => {
      q[i] = Number(input.value);
      out.textContent = `${(q[i] / DEG).toFixed(0)}°`;
      setIdleQ(q);
    });
    return el('div', { class: 'pose-row' },
      el('span', { class: 'pose-name mono', title: `${j.name} (${j.group})`, style: `border-color:${GROUP_COLORS[j.group] ?? '#999'}` }, j.name),
      input, out);
  });
  box.replaceChildren(...rows);
  setIdleQ(q);
}
