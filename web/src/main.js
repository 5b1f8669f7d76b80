// Entry point: builds the panels, wires them together and keeps the server status visible.

import { connection, robotsApi } from './api.js';
import { Library } from './library.js';
import { Player } from './player.js';
import { Training } from './training.js';
import { store } from './store.js';
import { $, el, fmt, toast } from './ui.js';
import { Viewer } from './viewer.js';

const viewer = new Viewer($('#viewer-canvas'), $('#viewer-labels'));
const library = new Library(viewer);
const player = new Player(viewer);
const training = new Training(library);
const robotDetails = new Map();
let robots = [];
let booted = false;

// Exposed for the devtools console (e.g. `ictrl.viewer.frame(ictrl.viewer.exe.robot)`).
window.ictrl = { viewer, library, player, training, store };

// --- server status ------------------------------------------------------------------------------------------

connection.addEventListener('change', () => {
  const pill = $('#server-status');
  const banner = $('#banner');
  if (connection.up) {
    pill.textContent = 'server connected';
    pill.className = 'pill pill-ok';
    const wasDown = !banner.hidden;
    banner.hidden = true;
    if (!booted) boot();
    else if (wasDown) { // catch up on what failed while the server was away
      library.refresh();
      training.refreshJobs();
      training.refreshCheckpoints();
    }
  } else {
    pill.textContent = 'server unreachable';
    pill.className = 'pill pill-bad';
    banner.hidden = false;
    banner.replaceChildren('Cannot reach the ictrl server at ', el('code', {}, location.origin),
      '. Is ', el('code', {}, 'ictrl serve'), ' running? Retrying every 3 s; the page picks up where it was when it answers.');
  }
});

// --- tabs -----------------------------------------------------------------------------------------------------

function showTab(name) {
  for (const tab of ['play', 'train']) {
    $(`#tab-${tab}`).setAttribute('aria-selected', String(tab === name));
    $(`#view-${tab}`).hidden = tab !== name;
  }
  if (location.hash !== `#${name}`) history.replaceState(null, '', `#${name}`);
  if (name === 'play') viewer.resize();
  else { training.refreshJobs(); training.refreshCheckpoints(); }
}
$('#tab-play').addEventListener('click', () => showTab('play'));
$('#tab-train').addEventListener('click', () => showTab('train'));

// --- robots ---------------------------------------------------------------------------------------------------

async function robotDetail(name) {
  if (!robotDetails.has(name)) robotDetails.set(name, robotsApi.get(name));
  try {
    return await robotDetails.get(name);
  } catch (e) {
    robotDetails.delete(name);
    throw e;
  }
}

async function pickRobot(name) {
  const select = $('#robot-select');
  select.value = name;
  const loading = $('#viewer-loading');
  loading.hidden = false;
  loading.textContent = `loading ${robots.find((r) => r.name === name)?.display_name ?? name}…`;
  try {
    const detail = await robotDetail(name);
    player.setRobot(detail);
    store.setRobot(name);
    const { missing } = await viewer.setRobot(detail);
    if (missing?.length) toast(`${detail.display_name}: ${missing.length} mesh file(s) failed to load`, 'error');
    select.title = `${detail.display_name}: ${detail.dof} DoF, ${fmt(detail.mass_kg, 1, ' kg')}, ${fmt(detail.height_m, 2, ' m')}, scale ${detail.scale}`;
    $('#viewer').dataset.robot = name;
    $('#viewer').dataset.ready = 'true';
  } catch (e) {
    toast(`Could not load robot ${name}: ${e.message}`, 'error');
  } finally {
    if ($('#robot-select').value === name) loading.hidden = true;
  }
}

$('#robot-select').addEventListener('change', (e) => {
  if (viewer.lineup) toggleLineup(false);
  pickRobot(e.target.value);
});

async function toggleLineup(on = !viewer.lineup) {
  const button = $('#opt-lineup');
  button.setAttribute('aria-pressed', String(on));
  if (!on) { viewer.hideLineup(); return; }
  if (player.rollout) player.stop();
  const loading = $('#viewer-loading');
  loading.hidden = false;
  loading.textContent = `loading all ${robots.length} robots…`;
  try {
    const details = await Promise.all(robots.map((r) => robotDetail(r.name)));
    await viewer.showLineup(details);
    $('#viewer').dataset.lineup = String(details.length);
  } catch (e) {
    toast(`Line-up failed: ${e.message}`, 'error');
  } finally {
    loading.hidden = true;
  }
}
$('#opt-lineup').addEventListener('click', () => toggleLineup());
viewer.addEventListener('pick', (e) => {
  toggleLineup(false);
  pickRobot(e.detail);
});

// --- view options -----------------------------------------------------------------------------------------

$('#opt-ghost').addEventListener('change', (e) => viewer.setOptions({ ghost: e.target.checked }));
$('#opt-layout').addEventListener('change', (e) => viewer.setOptions({ layout: e.target.value }));
$('#opt-follow').addEventListener('change', (e) => viewer.setOptions({ follow: e.target.checked }));
$('#opt-human').addEventListener('change', (e) => viewer.setOptions({ human: e.target.checked }));
$('#opt-frame').addEventListener('click', () => viewer.reframe());

// --- cross-panel events ----------------------------------------------------------------------------------

library.addEventListener('select', (e) => { player.setMotion(e.detail); training.onLibraryChange(); });
library.addEventListener('results', () => training.onLibraryChange());
library.addEventListener('categories', () => training.setCategories(library.categories()));
training.addEventListener('play', async (e) => {
  const c = e.detail;
  showTab('play');
  if (c.robot !== $('#robot-select').value) await pickRobot(c.robot);
  player.selectPolicy(c.id);
  toast(`Policy ${c.id} selected: pick a motion and start a rollout.`);
});

// --- boot -------------------------------------------------------------------------------------------------

async function boot() {
  booted = true;
  try {
    robots = await robotsApi.list();
  } catch (e) {
    booted = false; // retried when the connection comes back
    if (e.status !== 0) toast(`Could not list the robots: ${e.message}`, 'error');
    return;
  }
  const select = $('#robot-select');
  select.replaceChildren(...robots.map((r) => el('option', { value: r.name }, `${r.display_name} (${r.dof} DoF)`)));
  select.disabled = false;
  training.setRobots(robots);
  const saved = store.robot;
  const first = robots.find((r) => r.name === saved)?.name ?? robots[0]?.name;
  await Promise.all([
    training.refreshCheckpoints(),
    library.init().catch((e) => toast(`Could not load the motion library: ${e.message}`, 'error')),
    training.refreshJobs(),
  ]);
  if (first) await pickRobot(first);
  document.body.dataset.ready = 'true';
}

showTab(location.hash === '#train' ? 'train' : 'play');
boot();
