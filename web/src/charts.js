// Live line charts on uPlot: a chart owns a container, sizes itself to it, and is rebuilt only when its set of
// series changes (new reward terms appear as training logs them); otherwise new points are a setData.

import uPlot from 'uplot';

const PALETTE = ['#2f7fd8', '#e4572e', '#29a36a', '#9b5de5', '#f2a541', '#17a2b8', '#d6336c', '#6c757d', '#8d6e63', '#00897b'];

export class LiveChart {
  /**
   * @param {HTMLElement} container
   * @param {{height?: number, xLabel?: string, yRange?: [number, number], format?: (v: number) => string}} options
   */
  constructor(container, { height = 170, xLabel = 'env steps', yRange = null, format = null, liveLegend = true } = {}) {
    this.liveLegend = liveLegend;
    this.container = container;
    this.height = height;
    this.xLabel = xLabel;
    this.yRange = yRange;
    this.format = format;
    this.names = [];
    this.plot = null;
    this.data = [[]];
    this.empty = document.createElement('div');
    this.empty.className = 'chart-empty muted small';
    this.empty.textContent = 'no data yet';
    container.append(this.empty);
    container.dataset.points = '0';
    new ResizeObserver(() => this.#resize()).observe(container);
  }

  /** `xs` the x values, `series` a Map or object name → y values (same length as xs; null for gaps). */
  setData(xs, series) {
    const entries = series instanceof Map ? [...series.entries()] : Object.entries(series);
    const names = entries.map(([n]) => n);
    this.data = [xs, ...entries.map(([, ys]) => ys)];
    // points actually drawn: x values where at least one series has a number
    const points = xs.reduce((n, _, i) => n + (entries.some(([, ys]) => typeof ys[i] === 'number') ? 1 : 0), 0);
    this.container.dataset.points = String(points);
    this.container.dataset.series = names.join(',');
    this.empty.hidden = points > 0;
    if (!points) {
      this.plot?.destroy();
      this.plot = null;
      this.names = [];
      return;
    }
    if (!this.plot || names.join('\u0000') !== this.names.join('\u0000')) {
      this.names = names;
      this.#build();
    } else {
      this.plot.setData(this.data);
    }
  }

  clear() { this.setData([], {}); }

  #width() { return Math.max(120, this.container.clientWidth || 300); }

  #build() {
    this.plot?.destroy();
    const fmt = this.format;
    const opts = {
      width: this.#width(),
      height: this.height,
      legend: { live: this.liveLegend },
      cursor: { drag: { x: true, y: false } },
      scales: { x: { time: false }, y: this.yRange ? { range: this.yRange } : { auto: true } },
      axes: [
        { label: this.xLabel, labelSize: 18, size: 34, font: '11px system-ui', labelFont: '11px system-ui' },
        { size: 52, font: '11px system-ui', values: fmt ? (_, ticks) => ticks.map(fmt) : undefined },
      ],
      series: [
        { label: this.xLabel, value: (_, v) => (v == null ? '–' : String(Math.round(v))) },
        ...this.names.map((name, i) => ({
          label: name,
          stroke: PALETTE[i % PALETTE.length],
          width: 1.6,
          points: { size: 6 }, // uPlot shows them while points are sparse
          value: (_, v) => (v == null ? '–' : fmt ? fmt(v) : Number(v).toPrecision(4)),
        })),
      ],
    };
    this.plot = new uPlot(opts, this.data, this.container);
  }

  #resize() {
    if (this.plot) this.plot.setSize({ width: this.#width(), height: this.height });
  }
}
