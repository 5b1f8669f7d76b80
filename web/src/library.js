// Motion library panel: text search over the descriptions, category filter, the clip list and the selected
// clip's details; selecting a clip loads its human skeleton preview into the viewer.

import { motionsApi } from './api.js';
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

/** The text with the searched words wrapped in <mark>. */
function highlight(text, words) {
  if (!words.length) return text;
  const re = new RegExp(`\\b(${words.map((w) => w.replace(/[.*+?^${}()|[\]\\]/g, '\\$&')).join('|')})\\b`, 'gi');
  return text.split(re).map((part, i) => (i % 2 ? el('mark', {}, part) : part));
}
