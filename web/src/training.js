// Training dashboard: start a training or evaluation job, follow one job live (its events WebSocket, with
// GET polling as a fallback), plot its metrics lines (CleanRL names), show the APS priorities, cancel it; list
// the checkpoints with their evaluation reports.

import { checkpointsApi, jobsApi } from './api.js';
import { store } from './store.js';
import { LiveChart } from './charts.js';
import { $, $$, el, fmtCount, fmtMetric, fmtPercent, toast } from './ui.js';

const ACTIVE = new Set(['queued', 'running']);
const STEP_KEYS = ['global_step', 'step', 'env_steps', 'steps', 'charts/global_step'];

/** The numeric entries of a metrics line (nested `metrics`/`scalars` objects are merged in). */
export function flattenMetrics(line) {
  const out = {};
  if (!line || typeof line !== 'object') return out;
  for (const [k, v] of Object.entries(line)) {
    if (typeof v === 'number' && Number.isFinite(v)) out[k] = v;
    else if (v && typeof v === 'object' && !Array.isArray(v) && ['metrics', 'scalars', 'values', 'line'].includes(k)) {
      Object.assign(out, flattenMetrics(v));
    }
  }
  return out;
}

function stepOf(m) {
  for (const k of STEP_KEYS) if (typeof m[k] === 'number') return m[k];
  return null;
}

export class Training extends EventTarget {
  constructor(library) {
    super();
    this.library = library;
    this.robots = [];
    this.jobs = [];
    this.job = null; // {id, kind, state, progress, ws, lines: [flat metrics], aps, error, checkpoint}
    this.charts = {
      return: new LiveChart($('#chart-return')),
      rewards: new LiveChart($('#chart-rewards')),
      rates: new LiveChart($('#chart-rates'), { yRange: [0, 1], format: (v) => `${Math.round(v * 100)}%` }),
      sps: new LiveChart($('#chart-sps')),
      losses: new LiveChart($('#chart-losses')),
    };
    this.#wireForm();
    store.addEventListener('robot', (e) => this.setCurrentRobot(e.detail));
    setInterval(() => this.#poll(), 2000);
  }

  /** The checkpoint list (the store's). */
  get checkpoints() { return store.checkpoints; }

  setRobots(robots, current) {
    this.robots = robots;
    const sel = $('#job-robot');
    sel.replaceChildren(...robots.map((r) => el('option', { value: r.name }, r.display_name)));
    if (current) sel.value = current;
    this.#updateCheckpointPicker();
  }

  setCurrentRobot(name) {
    const sel = $('#job-robot');
    if (!this.job || !ACTIVE.has(this.job.state)) sel.value = name;
    this.#updateCheckpointPicker();
  }

  setCategories(categories) {
    $('#job-category').replaceChildren(...categories.map((c) => el('option', { value: c }, c)));
    this.#updateMotionSummary();
  }

  onLibraryChange() { this.#updateMotionSummary(); }

  // --- the new-job form -------------------------------------------------------------------------------------

  #kind() { return $('input[name="job-kind"]:checked').value; }

  #wireForm() {
    for (const r of $$('input[name="job-kind"]')) r.addEventListener('change', () => this.#syncFormKind());
    $('#job-motions').addEventListener('change', () => this.#updateMotionSummary());
    $('#job-category').addEventListener('change', () => this.#updateMotionSummary());
    $('#job-robot').addEventListener('change', () => this.#updateCheckpointPicker());
    $('#job-start').addEventListener('click', () => this.startJob());
    const syncDelta = () => {
      const targets = $('#job-method').value !== 'ictrl'; // the baselines output the targets: no δ
      $('#job-delta-unbounded').disabled = targets;
      for (const g of ['legs', 'torso', 'arms']) $(`#job-delta-${g}`).disabled = targets || $('#job-delta-unbounded').checked;
      // AMP's task reward is the root-following term itself, DeepMimic's reward its own terms: the field is I-CTRL's.
      $('#job-root-follow').disabled = targets;
    };
    $('#job-delta-unbounded').addEventListener('change', syncDelta);
    $('#job-method').addEventListener('change', () => {
      // The baselines start every episode at a random frame (reference state initialisation).
      $('#job-rsi').value = $('#job-method').value !== 'ictrl' ? '1' : '0';
      syncDelta();
    });
    $('#job-cancel').addEventListener('click', () => this.job && this.cancel(this.job.id));
    this.#syncFormKind();
  }

  #syncFormKind() {
    const train = this.#kind() === 'train';
    for (const x of $$('.train-only')) x.hidden = !train;
    for (const x of $$('.eval-only')) x.hidden = train;
    $('#job-start').textContent = train ? 'Start training' : 'Start evaluation';
  }

  /** The `motions` field of the job: a list of ids, a category name, or "all". */
  #motionsValue() {
    switch ($('#job-motions').value) {
      case 'selected': return this.library.selected ? [this.library.selected.id] : [];
      case 'results': return this.library.motions.map((m) => m.id);
      case 'category': return $('#job-category').value;
      default: return 'all';
    }
  }

  #updateMotionSummary() {
    const scope = $('#job-motions').value;
    for (const x of $$('.job-category-row')) x.hidden = scope !== 'category';
    const v = this.#motionsValue();
    const text = Array.isArray(v)
      ? (v.length ? `${v.length} motion${v.length === 1 ? '' : 's'}: ${v.slice(0, 4).join(', ')}${v.length > 4 ? ', …' : ''}` : 'none: pick a motion in the Play tab’s library')
      : v === 'all' ? `all ${this.library.all.length} motions` : `every “${v}” motion`;
    $('#job-motions-summary').textContent = text;
  }

  #updateCheckpointPicker() {
    const robot = $('#job-robot').value;
    const sel = $('#job-checkpoint');
    const current = sel.value;
    sel.replaceChildren(el('option', { value: 'zero' }, 'Reference only (baseline “zero”)'),
      ...this.checkpoints.filter((c) => c.robot === robot).map((c) => el('option', { value: c.id }, c.id)));
    if ([...sel.options].some((o) => o.value === current)) sel.value = current;
    else sel.value = this.checkpoints.find((c) => c.robot === robot && c.library)?.id ?? 'zero';
  }

  // The body of POST /api/jobs; a train job's fields are the shared training options (TrainOptions,
  // learn/src/config.rs; docs/API.md).
  #spec() {
    const robot = $('#job-robot').value;
    const motions = this.#motionsValue();
    if (Array.isArray(motions) && !motions.length) throw new Error('no motions: select one in the library (Play tab) or choose another scope');
    if (this.#kind() === 'train') {
      const n = Math.max(1, Math.floor(Number($('#job-budget').value)));
      const unit = $('#job-budget-unit').value;
      return {
        kind: 'train', robot, motions, [unit]: n,
        method: $('#job-method').value,
        delta: $('#job-delta-unbounded').checked
          ? { legs_deg: null, torso_deg: null, arms_deg: null } // unbounded: the API's JSON for +∞
          : {
            legs_deg: Number($('#job-delta-legs').value),
            torso_deg: Number($('#job-delta-torso').value),
            arms_deg: Number($('#job-delta-arms').value),
          },
        dr: $('#job-dr').checked,
        terrain: $('#job-terrain').value,
        ref_noise_deg: Math.min(90, Math.max(0, Number($('#job-ref-noise').value) || 0)),
        rsi: Math.min(1, Math.max(0, Number($('#job-rsi').value) || 0)),
        // Sent either way: the form says which rules the run (new or resumed) plays by.
        end_on_root_deviation: $('#job-root-dev').checked,
        root_deviation_factor: Math.min(20, Math.max(0.1, Number($('#job-root-dev-factor').value) || 1)),
        aps_redraw: $('#job-aps-redraw').checked,
        // The root-following reward's weight (0: off), sent either way for I-CTRL: on a resumed run it is the
        // weight from the resumed iteration on (a fine-tuning stage).
        ...($('#job-method').value === 'ictrl'
          ? { reward_weights: { root_follow: Math.min(10, Math.max(0, Number($('#job-root-follow').value) || 0)) } }
          : {}),
        seed: Math.max(0, Math.floor(Number($('#job-seed').value) || 0)),
      };
    }
    const policy = $('#job-checkpoint').value;
    return {
      kind: 'eval', robot, motions,
      ...(policy === 'zero' ? { baseline: 'zero' } : { checkpoint: policy }),
      noise_deg: $$('input[name="job-noise"]:checked').map((x) => Number(x.value)),
      episodes: Math.max(1, Math.floor(Number($('#job-episodes').value) || 1)),
    };
  }

  async startJob() {
    const status = $('#job-form-status');
    let spec;
    try { spec = this.#spec(); } catch (e) {
      status.textContent = e.message;
      status.className = 'status small status-error';
      return;
    }
    $('#job-start').disabled = true;
    status.textContent = `Starting a ${spec.kind} job…`;
    status.className = 'status small';
    try {
      const { id } = await jobsApi.create(spec);
      status.textContent = `Job ${id} started.`;
      status.className = 'status small status-ok';
      await this.refreshJobs();
      this.selectJob(id, spec.kind);
    } catch (e) {
      status.textContent = `Could not start the job: ${e.message}`;
      status.className = 'status small status-error';
    } finally {
      $('#job-start').disabled = false;
    }
  }

  // --- job list --------------------------------------------------------------------------------------------

  async refreshJobs() {
    try {
      this.jobs = await jobsApi.list();
    } catch {
      return; // the connection banner says why
    }
    const tbody = $('#job-table tbody');
    // newest first: ids are j<n> in the order the server made them (`created` has a resolution of a second)
    const num = (j) => Number(String(j.id).replace(/^\D+/, '')) || 0;
    const sorted = [...this.jobs].sort((a, b) => String(b.created).localeCompare(String(a.created)) || num(b) - num(a));
    tbody.replaceChildren(...sorted.map((j) => el('tr', {
      class: j.id === this.job?.id ? 'selected' : '', dataset: { job: j.id }, onclick: () => this.selectJob(j.id, j.kind),
    },
    el('td', { class: 'mono' }, j.id),
    el('td', {}, j.kind),
    el('td', {}, el('span', { class: `state state-${j.state}` }, j.state)),
    el('td', {}, el('progress', { max: 1, value: j.progress ?? 0 })),
    el('td', {}, ACTIVE.has(j.state)
      ? el('button', { type: 'button', class: 'small-button', onclick: (e) => { e.stopPropagation(); this.cancel(j.id); } }, 'cancel')
      : ''))));
    if (!sorted.length) tbody.append(el('tr', {}, el('td', { colspan: 5, class: 'muted' }, 'no jobs yet')));
  }

  async cancel(id) {
    try {
      await jobsApi.cancel(id);
      toast(`Cancelling job ${id}…`);
      this.refreshJobs();
    } catch (e) {
      toast(`Cancel failed: ${e.message}`, 'error');
    }
  }

  // --- one job, live ----------------------------------------------------------------------------------------

  async selectJob(id, kind = '') {
    if (this.job?.id === id) return;
    this.job?.ws?.close();
    const job = { id, kind, state: null, progress: 0, ws: null, lines: [], aps: [], error: null, checkpoint: null, report: null };
    this.job = job;
    for (const c of Object.values(this.charts)) c.clear();
    $('#job-title').textContent = `Job ${id}`;
    $('#job-error').hidden = true;
    this.#renderAps();
    for (const tr of $$('#job-table tbody tr')) tr.classList.toggle('selected', tr.dataset.job === id);
    try {
      this.#applyJobState(await jobsApi.get(id));
      const lines = await jobsApi.metrics(id);
      if (this.job !== job) return;
      for (const line of lines ?? []) this.#addLine(line, false);
      this.#redraw();
    } catch (e) {
      toast(`Job ${id}: ${e.message}`, 'error');
    }
    if (this.job === job && ACTIVE.has(job.state)) this.#openEvents(job);
  }

  #openEvents(job) {
    const ws = new WebSocket(jobsApi.eventsUrl(job.id));
    job.ws = ws;
    ws.onmessage = (event) => {
      if (this.job !== job) return;
      let msg;
      try { msg = JSON.parse(event.data); } catch { return; }
      // docs/API.md, server/src/api/jobs.rs: a `state` snapshot first, then `metrics` (one per training
      // iteration: {progress, iteration, global_step, metrics: <the metrics line>, aps, checkpoint}), `progress`
      // (evaluation) and `state` messages, and `{type: "end", state, error, checkpoint, progress}` last
      if (msg.type === 'end') {
        this.#applyJobState(msg);
        this.#refreshAfterEnd(job);
        return;
      }
      if (typeof msg.progress === 'number') job.progress = msg.progress;
      if (typeof msg.state === 'string') job.state = msg.state;
      if (Array.isArray(msg.aps) && msg.aps.length) { job.aps = msg.aps; this.#renderAps(); }
      if (msg.checkpoint) job.checkpoint = msg.checkpoint;
      if (msg.error) job.error = msg.error;
      if (msg.type === 'metrics' && msg.metrics) this.#addLine(msg.metrics, true);
      this.#renderJobHead();
    };
    ws.onclose = () => { if (this.job === job) job.ws = null; };
  }

  async #refreshAfterEnd(job) {
    try {
      this.#applyJobState(await jobsApi.get(job.id));
      const lines = await jobsApi.metrics(job.id);
      if (this.job === job && lines?.length > job.lines.length) {
        job.lines = [];
        for (const line of lines) this.#addLine(line, false);
        this.#redraw();
      }
    } catch { /* keep what we have */ }
    this.refreshJobs();
    this.refreshCheckpoints();
  }

  /** Fields of GET /api/jobs/{id} (or an end event) into the job view. */
  #applyJobState(s) {
    const job = this.job;
    if (!job || !s) return;
    const before = job.state;
    if (s.kind) job.kind = s.kind;
    if (s.state) job.state = s.state;
    if (typeof s.progress === 'number') job.progress = s.progress;
    if (Array.isArray(s.aps)) { job.aps = s.aps; this.#renderAps(); }
    if (s.checkpoint) job.checkpoint = s.checkpoint;
    if (s.error) job.error = s.error;
    if (s.report && typeof s.report === 'object') job.report = s.report;
    // GET /api/jobs/{id}: `metrics` is the latest iteration's (CleanRL names), its step is `global_step`
    if (s.metrics && typeof s.metrics === 'object') {
      job.latest = { ...flattenMetrics(s.metrics), ...(typeof s.global_step === 'number' ? { global_step: s.global_step } : {}) };
    }
    const ended = ACTIVE.has(before) && !ACTIVE.has(job.state); // seen running here, not an old job opened
    if (ended && job.state === 'failed') toast(`Job ${job.id} failed: ${job.error ?? 'no reason given'}`, 'error');
    if (ended && job.state === 'done') {
      const what = job.kind === 'eval' ? `evaluated ${job.checkpoint ?? 'the baseline'}` : job.checkpoint ? `checkpoint ${job.checkpoint}` : '';
      toast(`Job ${job.id} finished${what ? `: ${what}` : ''}.`, 'ok');
    }
    this.#renderJobHead();
  }

  #renderJobHead() {
    const job = this.job;
    if (!job) return;
    $('#job-state').replaceChildren(
      el('span', { class: `state state-${job.state}` }, job.state ?? '…'), ' ',
      job.kind ? `${job.kind} · ` : '',
      `${Math.round((job.progress ?? 0) * 100)} %`,
      job.checkpoint ? ` · checkpoint ${job.checkpoint}` : '',
      job.lines.length ? ` · ${job.lines.length} metrics lines` : '');
    $('#job-progress').value = job.progress ?? 0;
    const latest = { ...(job.latest ?? {}), ...(job.lines.at(-1) ?? {}) };
    if (job.report?.levels?.length) {
      // an evaluation job's report: the means per noise level (GET /api/jobs/{id} `report`)
      const rows = job.report.levels.map((l) => ({ noise_deg: l.noise_deg, ...l.mean }));
      $('#job-latest').replaceChildren(el('dt', {}, `evaluation of ${job.report.policy ?? job.checkpoint ?? '–'}`),
        el('dd', { class: 'job-report' }, renderValue(rows)));
    } else {
      $('#job-latest').replaceChildren(...Object.keys(latest).sort().flatMap((k) => [el('dt', {}, k), el('dd', {}, fmtMetric(k, latest[k]))]));
    }
    $('#job-cancel').disabled = !ACTIVE.has(job.state);
    const box = $('#job-error');
    box.hidden = job.state !== 'failed' && !job.error;
    if (!box.hidden) box.textContent = `Job ${job.id} ${job.state === 'failed' ? 'failed' : 'reported an error'}: ${job.error ?? 'no reason given by the server'}`;
  }

  #addLine(line, redraw) {
    const m = flattenMetrics(line);
    if (!Object.keys(m).some((k) => k.includes('/'))) return;
    const lines = this.job.lines;
    const step = stepOf(m);
    const last = lines[lines.length - 1];
    if (last && step !== null && stepOf(last) === step) lines[lines.length - 1] = { ...last, ...m };
    else lines.push(m);
    if (redraw) this.#redraw();
  }

  #redraw() {
    const lines = this.job?.lines ?? [];
    const xs = lines.map((m, i) => stepOf(m) ?? i + 1);
    const allKeys = [...new Set(lines.flatMap((m) => Object.keys(m)))].sort();
    // series named by the metric without its group prefix ("reward/joint" → "joint")
    const pick = (pred) => Object.fromEntries(allKeys.filter(pred)
      .map((k) => [k.slice(k.indexOf('/') + 1), lines.map((m) => (k in m ? m[k] : null))]));
    this.charts.return.setData(xs, pick((k) => k === 'charts/episodic_return'));
    this.charts.rewards.setData(xs, pick((k) => k.startsWith('reward/')));
    this.charts.rates.setData(xs, pick((k) => k === 'train/success_rate' || k === 'train/living_rate'));
    this.charts.sps.setData(xs, pick((k) => k === 'charts/SPS'));
    this.charts.losses.setData(xs, pick((k) => k.startsWith('losses/')));
    this.#renderJobHead();
  }

  #renderAps() {
    const box = $('#aps');
    const aps = this.job?.aps ?? [];
    if (!aps.length) {
      box.replaceChildren(el('div', { class: 'muted small' }, 'no APS state yet (training jobs report it)'));
      return;
    }
    const sorted = [...aps].sort((a, b) => (b.P ?? 0) - (a.P ?? 0));
    box.replaceChildren(el('table', { class: 'table aps-table' },
      el('thead', {}, el('tr', {}, el('th', {}, 'motion'), el('th', { title: 'completions' }, 'N'),
        el('th', { title: 'priority' }, 'P'), el('th', { title: 'clip start frame' }, 'S'))),
      el('tbody', {}, ...sorted.map((a) => el('tr', {},
        el('td', { class: 'mono' }, a.motion),
        el('td', {}, String(a.N ?? '–')),
        el('td', {}, el('div', { class: 'pbar', title: String(a.P) }, el('div', { style: `width:${Math.round(Math.max(0, Math.min(1, a.P ?? 0)) * 100)}%` })), ` ${(a.P ?? 0).toFixed(2)}`),
        el('td', {}, String(a.S ?? '–')))))));
  }

  async #poll() {
    const job = this.job;
    const trainVisible = !$('#view-train').hidden;
    const anyActive = this.jobs.some((j) => ACTIVE.has(j.state));
    if (trainVisible || anyActive) this.refreshJobs();
    if (!job || !ACTIVE.has(job.state)) return;
    try {
      const s = await jobsApi.get(job.id);
      if (this.job !== job) return;
      this.#applyJobState(s);
      // the WebSocket is the fast path; when it missed lines (or is closed), fetch them
      const latestStep = job.latest ? stepOf(job.latest) : null;
      const haveStep = job.lines.length ? stepOf(job.lines[job.lines.length - 1]) : null;
      if (!job.ws || (latestStep !== null && latestStep !== haveStep)) {
        const lines = await jobsApi.metrics(job.id);
        if (this.job === job && lines.length >= job.lines.length) {
          job.lines = [];
          for (const line of lines) this.#addLine(line, false);
          this.#redraw();
        }
      }
      if (!ACTIVE.has(job.state)) this.#refreshAfterEnd(job);
      else if (!job.ws) this.#openEvents(job);
    } catch { /* the banner says when the server is gone */ }
  }

  // --- checkpoints -----------------------------------------------------------------------------------------

  async refreshCheckpoints() {
    let list;
    try {
      list = await checkpointsApi.list();
    } catch {
      return;
    }
    store.setCheckpoints(list);
    this.#updateCheckpointPicker();
    const tbody = $('#ckpt-table tbody');
    tbody.replaceChildren(...this.checkpoints.map((c) => el('tr', { dataset: { checkpoint: c.id } },
      el('td', { title: `motions: ${Array.isArray(c.motions) ? c.motions.join(', ') : c.motions}` },
        el('div', { class: 'mono ckpt-id' }, c.id),
        el('div', { class: 'small muted' }, `${c.robot} · ${fmtCount(c.env_steps)} steps${c.created ? ` · ${String(c.created).slice(0, 16).replace('T', ' ')}` : ''}`)),
      el('td', { class: 'small' }, c.eval ? evalSummary(c.eval) : el('span', { class: 'muted' }, 'not evaluated')),
      el('td', { class: 'actions' },
        el('button', { type: 'button', class: 'small-button', onclick: () => this.showReport(c.id) }, 'report'),
        el('button', { type: 'button', class: 'small-button', onclick: () => this.dispatchEvent(new CustomEvent('play', { detail: c })) }, 'play'),
        el('button', { type: 'button', class: 'small-button danger', onclick: () => this.deleteCheckpoint(c.id) }, 'delete')))));
    if (!this.checkpoints.length) tbody.append(el('tr', {}, el('td', { colspan: 3, class: 'muted' }, 'no checkpoints yet')));
  }

  async showReport(id) {
    const box = $('#ckpt-report');
    box.hidden = false;
    box.replaceChildren(el('h2', {}, `Checkpoint ${id}`), el('div', { class: 'muted small' }, 'loading…'));
    try {
      // GET /api/checkpoints/{id}: the listing entry plus policy, config, evals [{file, summary, report}],
      // training {metrics_lines, last}, readme. The summary first; the long parts folded.
      const c = await checkpointsApi.get(id);
      const { policy, config, evals, training, readme, eval: _newest, ...rest } = c;
      const first = ['id', 'robot', 'motions', 'env_steps', 'iteration', 'delta', 'created', 'training_job', 'run', 'shipped'];
      const summary = Object.fromEntries([...first.filter((k) => k in rest), ...Object.keys(rest).filter((k) => !first.includes(k))]
        .map((k) => [k, rest[k]]));
      const fold = (title, value) => (value === null || value === undefined ? null
        : el('details', {}, el('summary', {}, title), typeof value === 'string' ? el('pre', { class: 'readme' }, value) : renderValue(value)));
      box.replaceChildren(...[el('h2', {}, `Checkpoint ${id}`,
        el('button', { type: 'button', class: 'small-button', onclick: () => { box.hidden = true; } }, 'close')),
      renderValue(summary),
      evals?.length
        ? el('div', {}, el('h3', {}, 'Evaluations: means per noise level, newest first'),
          renderValue(evals.flatMap((e) => (e.report?.levels ?? []).map((l) => ({
            file: e.file, noise_deg: l.noise_deg, motions: l.motions?.length, ...l.mean,
          })))))
        : el('p', { class: 'muted small' }, 'Not evaluated yet: start an evaluation job for it.'),
      fold(`Training (${training?.metrics_lines ?? 0} metrics lines; the last)`, training?.last ?? null),
      fold('Policy', policy),
      fold('Training configuration', config),
      fold('README', readme)].filter(Boolean));
      box.scrollIntoView({ block: 'nearest' });
    } catch (e) {
      box.replaceChildren(el('h2', {}, `Checkpoint ${id}`), el('div', { class: 'error-box' }, e.message));
    }
  }

  async deleteCheckpoint(id) {
    if (!window.confirm(`Delete checkpoint ${id}? Its files are removed from the server.`)) return;
    try {
      await checkpointsApi.remove(id);
      toast(`Deleted checkpoint ${id}.`, 'ok');
    } catch (e) {
      toast(`Could not delete ${id}: ${e.message}`, 'error');
    }
    this.refreshCheckpoints();
  }
}

function evalSummary(ev) {
  const parts = [];
  for (const [k, label] of [['living_rate', 'living'], ['success_rate', 'success'], ['style_dist_m', 'style'], ['root_pos_dist_m', 'root']]) {
    if (typeof ev[k] === 'number') parts.push(`${label} ${k.endsWith('rate') ? fmtPercent(ev[k], 0) : fmtMetric(k, ev[k])}`);
  }
  return parts.length ? parts.map((p) => el('div', {}, p)) : 'evaluated';
}

/** Any JSON value as nested definition lists; arrays of flat objects as tables. */
function renderValue(v, depth = 0) {
  if (v === null || v === undefined) return el('span', { class: 'muted' }, '–');
  if (Array.isArray(v)) {
    if (v.length && v.every((x) => x && typeof x === 'object' && !Array.isArray(x))) {
      const cols = [...new Set(v.flatMap((x) => Object.keys(x)))];
      return el('div', { class: 'table-scroll' }, el('table', { class: 'table' },
        el('thead', {}, el('tr', {}, ...cols.map((c) => el('th', {}, c)))),
        el('tbody', {}, ...v.map((x) => el('tr', {}, ...cols.map((c) => el('td', {},
          typeof x[c] === 'object' && x[c] !== null ? JSON.stringify(x[c]) : fmtMetric(c, x[c]))))))));
    }
    return el('span', { class: 'mono' }, v.map((x) => (typeof x === 'object' ? JSON.stringify(x) : String(x))).join(', '));
  }
  if (typeof v === 'object') {
    return el('dl', { class: `kv kv-nested depth-${depth}` }, ...Object.entries(v).flatMap(([k, x]) => [
      el('dt', {}, k), el('dd', {}, typeof x === 'object' && x !== null ? renderValue(x, depth + 1) : fmtMetric(k, x))]));
  }
  return document.createTextNode(String(v));
}
