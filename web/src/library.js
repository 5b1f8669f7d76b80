// Motion library panel: text search over the descriptions, category filter, the clip list and the selected
// clip's details; selecting a clip loads its human skeleton preview into the viewer. A BVH file dropped on the
// panel (or picked) is added as the user's motion: upload progress, what was detected, then the retargeting
// quality on every robot, and the new clip is selected, ready to play or train on.

import { motionsApi, robotsApi } from './api.js';
import { $, el, fmtDuration, debounce, toast } from './ui.js';

export class Library extends EventTarget {
  constructor(viewer) {
    super();
    this.viewer = viewer;
    this.search = $('#motion-search');
    this.category = $('#motion-category');
    this.list = $('#motion-list');
    this.count = $('#motion-count');
    this.detail = $('#motion-detail');
    this.motions = []; // the current (filtered) list
    this.all = []; // every clip, for the categories
    this.selected = null;
    this.requestSeq = 0;
    this.search.addEventListener('input', debounce(() => this.refresh(), 200));
    this.search.addEventListener('keydown', (e) => {
      if (e.key === 'Enter' && this.motions[0]) this.select(this.motions[0].id);
    });
    this.category.addEventListener('change', () => this.refresh());
    this.drop = $('#motion-drop');
    this.upload = $('#motion-upload');
    this.uploading = false;
    const panel = this.drop.closest('section') ?? this.drop;
    panel.addEventListener('dragover', (e) => {
      if (![...(e.dataTransfer?.types ?? [])].includes('Files')) return;
      e.preventDefault();
      this.drop.classList.add('dragging');
    });
    panel.addEventListener('dragleave', (e) => { if (!panel.contains(e.relatedTarget)) this.drop.classList.remove('dragging'); });
    panel.addEventListener('drop', (e) => {
      const file = e.dataTransfer?.files?.[0];
      if (!file) return;
      e.preventDefault();
      this.drop.classList.remove('dragging');
      this.addFile(file);
    });
    $('#motion-file').addEventListener('change', (e) => {
      const file = e.target.files?.[0];
      e.target.value = '';
      if (file) this.addFile(file);
    });
  }

  /** Adds a BVH file as the user's motion and reports on it; a refused file changes nothing. */
  async addFile(file) {
    if (this.uploading) return toast('A motion is being added; wait for it to finish.', 'error');
    this.uploading = true;
    const box = this.upload;
    box.hidden = false;
    box.classList.remove('error');
    const line = el('div', {}, `Uploading ${file.name}…`);
    box.replaceChildren(line);
    try {
      const added = await motionsApi.add(file, {}, (f) => { line.textContent = `Uploading ${file.name}: ${Math.round(f * 100)} %`; });
      const m = added.motion;
      const imp = added.import;
      const s = imp.settings;
      line.textContent = `Added ${m.id}: ${fmtDuration(m.duration_s)}, ${m.frames} frames at ${m.fps} fps.`;
      box.append(el('div', { class: 'muted' },
        `Read as ${s.naming} joint names, up ${axisName(s.axes.up)}, unit ${imp.unit} (head ${imp.head_height_m.toFixed(2)} m above the feet); frame 0 ${imp.first_frame}.`));
      await this.init();
      await this.select(m.id);
      const robots = await robotsApi.list();
      const status = el('div', { id: 'motion-upload-progress' }, `Retargeting onto ${robots.length} robots…`);
      const body = el('tbody');
      box.append(status, el('table', { id: 'motion-quality' },
        el('thead', {}, el('tr', {}, el('th', {}, 'robot'), el('th', { title: 'mean / max limb-direction error' }, 'limb error'),
          el('th', { title: 'joint values outside their limits (frames × joints)' }, 'limits'),
          el('th', { title: 'deepest foot point below the ground' }, 'penetration'))),
        body));
      let done = 0;
      for (const r of robots) {
        const name = r.name;
        try {
          const { report } = await motionsApi.report(name, m.id);
          body.append(el('tr', { dataset: { robot: name } }, el('td', {}, name),
            el('td', {}, `${report.limb_error_mean_deg.toFixed(1)}° / ${report.limb_error_max_deg.toFixed(0)}°`),
            el('td', {}, String(report.joint_limit_violations)),
            el('td', {}, `${(report.max_foot_penetration_m * 1000).toFixed(1)} mm`)));
        } catch (e) {
          body.append(el('tr', { dataset: { robot: name } }, el('td', {}, name), el('td', { colspan: 3 }, `failed: ${e.detail ?? e.message}`)));
        }
        done += 1;
        status.textContent = done < robots.length ? `Retargeting onto the robots: ${done} of ${robots.length}…` : `Retargeted onto ${robots.length} robots. Pick a robot and press Start to play it.`;
      }
      this.dispatchEvent(new CustomEvent('added', { detail: m }));
    } catch (e) {
      box.classList.add('error');
      box.replaceChildren(el('strong', {}, `${file.name} was not added`), el('div', { id: 'motion-upload-error' }, e.detail ?? e.message));
    } finally {
      this.uploading = false;
    }
  }

  /** Deletes one of the user's motions after asking. */
  async remove(m) {
    if (!window.confirm(`Delete your motion ${m.id}? Its BVH file is removed from your motions folder.`)) return;
    try {
      await motionsApi.remove(m.id);
      toast(`Deleted ${m.id}`);
      this.selected = null;
      this.detail.hidden = true;
      await this.init();
    } catch (e) {
      toast(`Could not delete ${m.id}: ${e.message}`, 'error');
    }
  }

  async init() {
    this.all = await motionsApi.list();
    const categories = [...new Set(this.all.map((m) => m.category))].sort();
    this.category.replaceChildren(el('option', { value: '' }, `All categories (${this.all.length})`),
      ...categories.map((c) => el('option', { value: c }, `${c} (${this.all.filter((m) => m.category === c).length})`)));
    this.render(this.all);
    this.dispatchEvent(new Event('categories'));
  }

  categories() {
    return [...new Set(this.all.map((m) => m.category))].sort();
  }

  async refresh() {
    const seq = ++this.requestSeq;
    const search = this.search.value.trim();
    const category = this.category.value;
    try {
      const motions = await motionsApi.list({ search: search || undefined, category: category || undefined });
      if (seq === this.requestSeq) this.render(motions, search);
    } catch (e) {
      if (seq === this.requestSeq) this.count.textContent = `Search failed: ${e.message}`;
    }
  }

  render(motions, search = '') {
    this.motions = motions;
    this.count.textContent = search
      ? `${motions.length} motion${motions.length === 1 ? '' : 's'} matching “${search}”`
      : `${motions.length} motion${motions.length === 1 ? '' : 's'}`;
    const words = search.toLowerCase().split(/[^\p{L}\p{N}]+/u).filter((w) => w.length > 1);
    this.list.replaceChildren(...motions.map((m) => {
      const text = m.texts?.[0] ?? '';
      return el('li', {
        role: 'option',
        tabindex: 0,
        'aria-selected': m.id === this.selected?.id ? 'true' : 'false',
        dataset: { motion: m.id },
        onclick: () => this.select(m.id),
        onkeydown: (e) => { if (e.key === 'Enter' || e.key === ' ') { e.preventDefault(); this.select(m.id); } },
      },
      el('div', { class: 'motion-head' },
        el('span', { class: 'motion-id mono' }, m.id),
        el('span', { class: `badge cat-${m.category}` }, m.category),
        m.user ? el('span', { class: 'badge yours', title: 'added by you' }, 'yours') : false,
        el('span', { class: 'muted small motion-dur' }, fmtDuration(m.duration_s))),
      el('div', { class: 'motion-text' }, highlight(text, words)));
    }));
    this.dispatchEvent(new Event('results'));
  }

  /** Selects a clip by id: details, and the human preview in the viewer. */
  async select(id) {
    const m = this.motions.find((x) => x.id === id) ?? this.all.find((x) => x.id === id);
    if (!m) return;
    this.selected = m;
    for (const li of this.list.children) li.setAttribute('aria-selected', li.dataset.motion === id ? 'true' : 'false');
    this.detail.hidden = false;
    this.detail.replaceChildren(
      el('div', { class: 'motion-head' },
        el('strong', { class: 'mono' }, m.id),
        el('span', { class: `badge cat-${m.category}` }, m.category)),
      el('div', { class: 'small muted' }, `${fmtDuration(m.duration_s)} · ${m.frames} frames at ${m.fps} fps`),
      el('ul', { class: 'texts' }, ...(m.texts ?? []).map((t) => el('li', {}, t))),
      el('div', { class: 'tags' }, ...(m.tags ?? []).map((t) => el('span', { class: 'tag' }, t))),
      // '' rather than false when there is no button: replaceChildren, unlike el(), would print "false".
      m.user ? el('button', { type: 'button', class: 'small', id: 'motion-delete', onclick: () => this.remove(m) }, 'Delete this motion') : '',
      el('div', { class: 'small muted', id: 'preview-status' }, 'loading the human preview…'));
    this.dispatchEvent(new CustomEvent('select', { detail: m }));
    try {
      const human = await motionsApi.human(id, 30);
      if (this.selected?.id !== id) return;
      this.viewer.setHumanPreview(human);
      const s = $('#preview-status');
      if (s) s.textContent = `human preview: ${human.joints.length} joints, ${human.frames.length} frames at ${human.fps} fps (orange, beside the robot)`;
    } catch (e) {
      const s = $('#preview-status');
      if (s) s.textContent = `no human preview: ${e.message}`;
      toast(`Human preview of ${id} failed: ${e.message}`, 'error');
    }
  }
}

/** `x` → `+X`, `-z` → `-Z`. */
function axisName(a) {
  return a.startsWith('-') ? a.toUpperCase() : `+${a.toUpperCase()}`;
}

/** The text with the searched words wrapped in <mark>. */
function highlight(text, words) {
  if (!words.length) return text;
  const re = new RegExp(`\\b(${words.map((w) => w.replace(/[.*+?^${}()|[\]\\]/g, '\\$&')).join('|')})\\b`, 'gi');
  return text.split(re).map((part, i) => (i % 2 ? el('mark', {}, part) : part));
}
