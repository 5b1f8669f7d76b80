// Rollout player: starts a rollout (POST /api/rollouts), plays its WebSocket stream into the viewer with
// latest-frame-wins (a message only replaces `latest`; the animation frame applies whatever is newest), and sends
// the live controls: play / pause / seek / speed / restart, δ per group and noise. Also the live errors, the
// final metrics, the .rrd download and the joint sliders of the idle robot. Parts: player/residual.js (the
// residual bars), player/pose-sliders.js (the idle robot's joint sliders), player/groups.js (joint groups).

import { rolloutsApi } from './api.js';
import { LiveChart } from './charts.js';
import { store } from './store.js';
import { $, el, fmt, fmtBytes, fmtCount, fmtMetric, fmtPercent, throttle, toast } from './ui.js';

import { DEG, GROUPS } from './player/groups.js';
import { buildPoseSliders } from './player/pose-sliders.js';
import { drawResidualBars } from './player/residual.js';

export class Player extends EventTarget {
  constructor(viewer) {
    super();
    this.viewer = viewer;
    this.robot = null; // GET /api/robots/{name}
    this.motion = null; // the selected library entry
    this.rollout = null; // {id, ws, spec, frames, state, recording}
    this.latest = null; // newest frame message (latest frame wins)
    this.applied = null;
    this.stats = { received: 0, windowStart: performance.now(), windowCount: 0, rate: 0 };
    this.seeking = false;
    this.downloading = false; // a .rrd download in progress
    this.errorSeries = { t: [], style: [], rootPos: [] };

    this.ui = {
      policy: $('#ro-policy'), terrain: $('#ro-terrain'), seed: $('#ro-seed'), record: $('#ro-record'),
      start: $('#ro-start'), stop: $('#ro-stop'), rrd: $('#ro-rrd'), status: $('#ro-status'),
      play: $('#play-toggle'), restart: $('#play-restart'), seek: $('#play-seek'), time: $('#play-time'),
      speed: $('#play-speed'), hud: $('#hud'), streamDelta: $('#stream-delta'), bars: $('#residual-bars'),
      final: $('#final-metrics'), poseBox: $('#pose-sliders'),
    };
    this.sliders = Object.fromEntries(GROUPS.map((g) => [g, $(`#delta-${g}`)]));
    this.noise = $('#noise');
    this.unbounded = $('#delta-unbounded');
    this.errorChart = new LiveChart($('#error-chart'), { height: 110, xLabel: 't (s)', liveLegend: false });

    this.#wireControls();
    store.addEventListener('checkpoints', (e) => this.setCheckpoints(e.detail));
    viewer.addHook(() => this.#applyLatest());
    setInterval(() => this.#updateHud(), 250);
  }

  // --- inputs from the rest of the page ---------------------------------------------------------------------

  setRobot(detail) {
    this.stop();
    this.robot = detail;
    this.#syncDeltaSliders();
    this.#buildPoseSliders();
    this.setCheckpoints(store.checkpoints);
    this.#updateStartButton();
  }

  setMotion(motion) {
    this.motion = motion;
    this.#updateStartButton();
    if (!this.rollout) this.#status(`Ready: ${motion.id} on ${this.robot?.display_name ?? '…'}.`);
  }

  /** Checkpoints for the picker (only the current robot's are offered), plus "reference only". The choice is
   * kept while it is offered; otherwise the robot's library policy is picked when it has one. */
  setCheckpoints(list) {
    const current = this.ui.policy.value;
    const mine = list.filter((c) => !this.robot || c.robot === this.robot.name);
    this.checkpoints = new Map(mine.map((c) => [c.id, c]));
    this.ui.policy.replaceChildren(
      el('option', { value: 'zero' }, 'Reference only (policy “zero”)'),
      ...mine.map((c) => el('option', { value: c.id },
        `${c.id} · ${fmtCount(c.env_steps)} steps${c.eval?.success_rate != null ? ` · success ${fmtPercent(c.eval.success_rate, 0)}` : ''}`)));
    const library = mine.find((c) => c.library)?.id;
    const kept = [...this.ui.policy.options].some((o) => o.value === current) ? current : null;
    this.ui.policy.value = kept ?? library ?? 'zero';
    if (!kept && library) this.#applyPolicyDelta();
  }

  selectPolicy(id) {
    if ([...this.ui.policy.options].some((o) => o.value === id)) {
      this.ui.policy.value = id;
      this.#applyPolicyDelta();
    }
  }

  /** Sets the δ controls to the δ the chosen checkpoint was trained with (an unbounded policy plays unbounded). */
  #applyPolicyDelta() {
    const d = this.checkpoints?.get(this.ui.policy.value)?.delta;
    if (!d) { this.#syncDeltaSliders(); return; }
    const values = GROUPS.map((g) => d[`${g}_deg`]);
    this.unbounded.checked = values.every((v) => v == null);
    GROUPS.forEach((g, i) => {
      const s = this.sliders[g];
      // The sliders cannot say "unbounded" for one group alone: such a group goes to the slider's maximum.
      if (!this.unbounded.checked) s.value = String(values[i] ?? s.max);
      $(`#delta-${g}-out`).textContent = `${s.value}°`;
    });
    this.#syncDeltaSliders();
  }

  /** δ per group in degrees; null means unbounded (the API's JSON for +∞). */
  delta() {
    if (this.unbounded.checked) return { legs_deg: null, torso_deg: null, arms_deg: null };
    return {
      legs_deg: Number(this.sliders.legs.value),
      torso_deg: Number(this.sliders.torso.value),
      arms_deg: Number(this.sliders.arms.value),
    };
  }

  // --- rollout lifecycle ------------------------------------------------------------------------------------

  /** Starts a rollout of the selected motion with the form's settings (`overrides` replace spec fields). */
  async start(overrides = {}) {
    if (!this.robot || !this.motion) return;
    this.stop();
    const spec = {
      robot: this.robot.name,
      motion: this.motion.id,
      policy: this.ui.policy.value || 'zero',
      delta: this.delta(),
      noise_deg: Number(this.noise.value),
      seed: Math.max(0, Math.floor(Number(this.ui.seed.value) || 0)),
      terrain: this.ui.terrain.value,
      speed: Number(this.ui.speed.value),
      record: this.ui.record.checked,
      ...overrides,
    };
    this.ui.start.disabled = true;
    this.#status(`Starting ${spec.motion} on ${this.robot.display_name} with ${spec.policy === 'zero' ? 'the reference only' : spec.policy}…`);
    let id;
    try {
      ({ id } = await rolloutsApi.create(spec));
    } catch (e) {
      this.#status(`Could not start the rollout: ${e.message}`, 'error');
      this.#updateStartButton();
      return;
    }
    const rollout = { id, spec, frames: this.motion.frames, state: 'connecting', recording: spec.record, ws: null };
    rollout.ended = new Promise((resolve) => { rollout.markEnded = resolve; });
    this.rollout = rollout;
    this.#resetStreamState();
    this.#connect(rollout);
    this.#updateStartButton();
    this.dispatchEvent(new Event('change'));
  }

  #connect(rollout) {
    const ws = new WebSocket(rolloutsApi.wsUrl(rollout.id));
    rollout.ws = ws;
    ws.onopen = () => {
      if (this.rollout !== rollout) return;
      rollout.state = 'playing';
      this.viewer.setStreaming(true);
      this.#status(`Rollout ${rollout.id}: streaming.`);
      this.#syncButtons();
    };
    ws.onmessage = (event) => {
      if (this.rollout !== rollout) return;
      let msg;
      try { msg = JSON.parse(event.data); } catch { return; }
      if (msg.type === 'frame') {
        this.latest = msg; // latest frame wins: older unrendered frames are dropped
        this.stats.received++;
        this.stats.windowCount++;
        if (rollout.state === 'ended') rollout.state = 'playing'; // after a restart
        this.viewer.requestRender();
      } else if (msg.type === 'end') {
        this.#onEnd(rollout, msg);
      } else if (msg.type === 'error') {
        toast(`Rollout: ${msg.detail}`, 'error');
        this.#status(`Server: ${msg.detail}`, 'error');
      }
    };
    ws.onerror = () => {
      if (this.rollout === rollout) this.#status(`The stream of rollout ${rollout.id} failed (is the server still running?).`, 'error');
    };
    ws.onclose = (event) => {
      rollout.markEnded(); // a waiting .rrd download tries once more
      if (this.rollout !== rollout) return;
      if (rollout.state !== 'ended' && rollout.state !== 'stopped') {
        rollout.state = 'closed';
        this.#status(`The server closed the stream of rollout ${rollout.id}${event.reason ? `: ${event.reason}` : ''}.`, 'error');
      }
      this.#syncButtons();
    };
  }

  async #onEnd(rollout, msg) {
    rollout.state = 'ended';
    if (rollout.recording) rollout.recordingDone = true; // the server has finished the .rrd (the first episode)
    rollout.markEnded();
    this.#syncButtons();
    let metrics = msg.metrics;
    if (!metrics) {
      // GET /api/rollouts/{id} → {id, spec, status: {state, frame, frames, metrics, error, recording}}
      try { metrics = (await rolloutsApi.get(rollout.id))?.status?.metrics; } catch { /* shown as missing */ }
    }
    this.#showMetrics(metrics);
    this.#status(`Rollout ${rollout.id} finished.`, 'ok');
    this.dispatchEvent(new Event('change'));
  }

  stop() {
    const r = this.rollout;
    if (!r) return;
    r.state = 'stopped';
    r.markEnded();
    if (r.ws && r.ws.readyState <= WebSocket.OPEN) r.ws.close(1000, 'stopped by the user');
    this.rollout = null;
    this.latest = this.applied = null;
    this.viewer.setStreaming(false);
    this.#syncButtons();
    this.#updateStartButton();
    this.#status('Stopped.');
    this.dispatchEvent(new Event('change'));
  }

  send(message) {
    const ws = this.rollout?.ws;
    if (!ws || ws.readyState !== WebSocket.OPEN) return false;
    ws.send(JSON.stringify(message));
    return true;
  }

  togglePlay() {
    const r = this.rollout;
    if (!r) return;
    if (r.state === 'ended') this.restart();
    else if (r.state === 'paused') { if (this.send({ type: 'resume' })) r.state = 'playing'; }
    else if (r.state === 'playing') { if (this.send({ type: 'pause' })) r.state = 'paused'; }
    this.#syncButtons();
  }

  restart() {
    if (!this.send({ type: 'restart' })) return;
    this.rollout.state = 'playing';
    this.#resetStreamState(false);
    this.#syncButtons();
  }

  /**
   * Downloads the rerun .rrd of the current rollout. The server records a rollout from its first frame when it is
   * created with `record: true` and serves the file once the episode has ended (docs/API.md), so a rollout that
   * is not recorded is started again, recorded, with the same settings (and the current δ and noise); the file
   * downloads when that episode ends.
   */
  async recordRrd() {
    let r = this.rollout;
    if (!r || this.downloading) return;
    this.downloading = true;
    const button = this.ui.rrd;
    button.disabled = true;
    const label = button.querySelector('span');
    label.textContent = 'recording…';
    try {
      if (!r.recording) {
        await this.start({ record: true });
        if (!this.rollout || this.rollout === r) throw new Error('the recorded rollout did not start');
        r = this.rollout;
      }
      if (!r.recordingDone) {
        this.#status(`Recording rollout ${r.id}; the .rrd downloads when the episode ends.`);
        label.textContent = 'recording until the end…';
        await r.ended; // the first end of the episode (or the stream going away)
      }
      if (!r.recordingDone) throw new Error(`rollout ${r.id} ${r.state === 'stopped' ? 'was stopped' : 'lost its stream'} before the end of the episode`);
      const blob = await rolloutsApi.recording(r.id);
      const name = `${r.spec.robot}_${r.spec.motion}_${r.id}.rrd`;
      const url = URL.createObjectURL(blob);
      const a = el('a', { href: url, download: name, hidden: true });
      document.body.append(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 30000);
      toast(`Downloaded ${name} (${fmtBytes(blob.size)}). Open it with \`rerun ${name}\`.`, 'ok');
      this.#status(`Rollout ${r.id} finished; recording downloaded as ${name}.`, 'ok');
    } catch (e) {
      toast(`Recording failed: ${e.message}`, 'error');
    } finally {
      this.downloading = false;
      label.textContent = 'Record .rrd';
      this.#syncButtons();
    }
  }

  // --- controls ----------------------------------------------------------------------------------------------

  #wireControls() {
    const u = this.ui;
    u.start.addEventListener('click', () => this.start());
    u.stop.addEventListener('click', () => this.stop());
    u.rrd.addEventListener('click', () => this.recordRrd());
    u.play.addEventListener('click', () => this.togglePlay());
    u.restart.addEventListener('click', () => this.restart());
    u.speed.addEventListener('change', () => this.send({ type: 'speed', speed: Number(u.speed.value) }));
    u.seek.addEventListener('input', () => {
      this.seeking = true;
      this.#showTime(Number(u.seek.value), this.rollout?.frames);
    });
    u.seek.addEventListener('change', () => {
      this.seeking = false;
      this.send({ type: 'seek', frame: Number(u.seek.value) });
    });

    u.policy.addEventListener('change', () => this.#applyPolicyDelta());
    const sendDelta = throttle(() => this.send({ type: 'set_delta', ...this.delta() }), 100);
    for (const g of GROUPS) {
      const s = this.sliders[g];
      const out = $(`#delta-${g}-out`);
      s.addEventListener('input', () => { out.textContent = `${s.value}°`; sendDelta(); });
    }
    this.unbounded.addEventListener('change', () => { this.#syncDeltaSliders(); sendDelta(); });
    const sendNoise = throttle(() => this.send({ type: 'set_noise', noise_deg: Number(this.noise.value) }), 100);
    this.noise.addEventListener('input', () => { $('#noise-out').textContent = `${this.noise.value}°`; sendNoise(); });

    $('#pose-reset').addEventListener('click', () => this.#buildPoseSliders());
    document.addEventListener('keydown', (e) => {
      if (e.code !== 'Space' || e.target.closest('input, select, textarea, button, [contenteditable]')) return;
      if (!this.rollout || document.getElementById('view-play').hidden) return;
      e.preventDefault();
      this.togglePlay();
    });
  }

  /** Sliders of groups the robot has, unless δ is unbounded or the policy outputs its PD targets itself (a
   * DeepMimic or AMP baseline: no residual, so no δ). */
  #syncDeltaSliders() {
    const method = this.checkpoints?.get(this.ui.policy.value)?.method;
    const targets = method !== undefined && method !== 'ictrl';
    this.unbounded.disabled = targets;
    this.unbounded.title = targets ? `A ${method === 'amp' ? 'AMP' : 'DeepMimic'} policy outputs its PD targets: δ does not apply` : '';
    for (const g of GROUPS) {
      const empty = !(this.robot?.groups?.[g]?.length);
      this.sliders[g].disabled = empty || targets || this.unbounded.checked;
      this.sliders[g].title = empty ? `${this.robot?.display_name ?? 'this robot'} has no ${g} joints`
        : targets ? `A ${method === 'amp' ? 'AMP' : 'DeepMimic'} policy outputs its PD targets: δ does not apply` : '';
    }
  }

  #updateStartButton() {
    this.ui.start.disabled = !(this.robot && this.motion);
    this.ui.start.title = this.motion ? '' : 'Pick a motion in the library first';
  }

  #syncButtons() {
    const r = this.rollout;
    const live = !!r && r.ws?.readyState === WebSocket.OPEN;
    const u = this.ui;
    u.play.disabled = !live;
    u.restart.disabled = !live;
    u.seek.disabled = !live;
    u.stop.disabled = !r;
    u.rrd.disabled = !r || !!this.downloading;
    const [icon, title] = r?.state === 'playing' ? ['pause', 'Pause'] : r?.state === 'ended' ? ['restart', 'Replay'] : ['play', 'Play'];
    u.play.querySelector('use').setAttribute('href', `#i-${icon}`);
    u.play.title = `${title} (space)`;
    u.play.setAttribute('aria-label', title);
    for (const x of this.ui.poseBox.querySelectorAll('input')) x.disabled = !!r;
  }

  #status(text, kind = '') {
    this.ui.status.textContent = text;
    this.ui.status.className = `status small ${kind ? `status-${kind}` : ''}`;
  }

  // --- stream → view ------------------------------------------------------------------------------------------

  #resetStreamState(clearMetrics = true) {
    this.latest = this.applied = null;
    this.errorSeries = { t: [], style: [], rootPos: [] };
    this.errorChart.clear();
    if (clearMetrics) this.#showMetrics(null);
    this.stats.received = 0;
  }

  /** Animation-frame hook: applies the newest frame, if any arrived since the last render. */
  #applyLatest() {
    const msg = this.latest;
    if (!msg || msg === this.applied) return false;
    this.applied = msg;
    this.viewer.applyFrame(msg);
    const r = this.rollout;
    if (r && typeof msg.frames === 'number') r.frames = msg.frames;
    if (!this.seeking) {
      this.ui.seek.max = String(Math.max(0, (r?.frames ?? 1) - 1));
      this.ui.seek.value = String(msg.frame ?? 0);
      this.#showTime(msg.frame, r?.frames, msg.t);
    }
    const e = msg.errors ?? {};
    $('#err-style').textContent = fmt(e.style_dist_m, 3, ' m');
    $('#err-rootpos').textContent = fmt(e.root_pos_dist_m, 3, ' m');
    $('#err-rootrot').textContent = fmt(e.root_rot_dist_deg, 1, '°');
    $('#err-rootahead').textContent = `${fmt(e.root_ahead_m, 2, '')} / ${fmt(e.root_left_m, 2, ' m')}`;
    $('#err-reward').textContent = fmt(msg.reward, 3);
    this.#showStreamDelta(msg);
    this.#drawResidual(msg);
    this.#pushErrors(msg);
    return true;
  }

  #showTime(frame, frames, t) {
    const time = typeof t === 'number' ? `${t.toFixed(2)} s · ` : '';
    this.ui.time.textContent = `${time}frame ${frame ?? 0} / ${frames ?? '–'}`;
  }

  #showStreamDelta(msg) {
    const d = msg.delta;
    const box = this.ui.streamDelta;
    if (d && !Array.isArray(d) && typeof d === 'object') {
      const parts = GROUPS.map((g) => `${g} ${d[`${g}_deg`] === null ? '∞' : fmt(d[`${g}_deg`], 0, '°')}`);
      box.textContent = `stream δ: ${parts.join(' · ')}`;
      box.dataset.legs = String(d.legs_deg);
      box.dataset.torso = String(d.torso_deg);
      box.dataset.arms = String(d.arms_deg);
    } else if (Array.isArray(d)) {
      box.textContent = `stream δ: per joint, max ${fmt(Math.max(...d) / DEG, 1, '°')}`;
    }
    const noise = msg.noise_deg;
    if (typeof noise === 'number') box.textContent += ` · noise ${fmt(noise, 1, '°')}`;
  }

  /** Bars of q_des − q_ref per joint, as a fraction of the joint's group bound δ (the bounded residual). */
  #drawResidual(msg) {
    if (this.robot) drawResidualBars(this.ui.bars, msg, this.robot.joints, this.delta());
  }

  #pushErrors(msg) {
    const e = msg.errors;
    if (!e || typeof msg.t !== 'number') return;
    const s = this.errorSeries;
    if (s.t.length && msg.t < s.t[s.t.length - 1]) this.errorSeries = { t: [], style: [], rootPos: [] };
    const z = this.errorSeries;
    z.t.push(msg.t);
    z.style.push(e.style_dist_m ?? null);
    z.rootPos.push(e.root_pos_dist_m ?? null);
    if (z.t.length > 5000) for (const k of Object.keys(z)) z[k].splice(0, 1000);
    this.#redrawErrors();
  }

  #redrawErrors = throttle(() => {
    const z = this.errorSeries;
    this.errorChart.setData(z.t, { 'style (m)': z.style, 'root pos (m)': z.rootPos });
  }, 200);

  #showMetrics(metrics) {
    const box = this.ui.final;
    if (!metrics || typeof metrics !== 'object') {
      box.replaceChildren(el('dt', { class: 'muted' }, '–'), el('dd'));
      box.dataset.ready = 'false';
      return;
    }
    box.replaceChildren(...Object.entries(metrics).flatMap(([k, v]) =>
      typeof v === 'object' && v !== null ? [] : [el('dt', {}, k.replace(/_/g, ' ')), el('dd', { dataset: { metric: k } }, fmtMetric(k, v))]));
    box.dataset.ready = 'true';
  }

  #updateHud() {
    const now = performance.now();
    const s = this.stats;
    if (now - s.windowStart >= 1000) {
      s.rate = (s.windowCount * 1000) / (now - s.windowStart);
      s.windowStart = now;
      s.windowCount = 0;
    }
    const r = this.rollout;
    const hud = this.ui.hud;
    const robot = this.robot?.display_name ?? '–';
    if (!r) {
      hud.textContent = `${robot} · idle`;
    } else {
      const f = this.applied;
      hud.textContent = `${robot} · ${r.spec.motion} · ${r.spec.policy === 'zero' ? 'reference only' : r.spec.policy} · `
        + `${r.state} · frame ${f?.frame ?? '–'} / ${r.frames ?? '–'} · ${s.rate.toFixed(0)} msg/s · ${this.viewer.fps.toFixed(0)} fps`;
    }
    hud.dataset.framesReceived = String(s.received);
    hud.dataset.frame = String(this.applied?.frame ?? -1);
    hud.dataset.state = r?.state ?? 'idle';
  }

  // --- joint sliders of the idle robot -----------------------------------------------------------------------

  #buildPoseSliders() {
    if (this.robot) buildPoseSliders(this.ui.poseBox, this.robot, (q) => this.viewer.setIdleQ(q));
    this.#syncButtons();
  }

}
