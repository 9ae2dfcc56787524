"""The inline style and script of the study page (no file, font or library is loaded from anywhere).

The script's random draws (``fnv1a``, ``mulberry32``, ``plan``) are the recipe
of :mod:`motionkit.study.rater_order`; ``tests/test_study_browser.py`` checks in
a real browser that both give every rater the same order and sides.
"""

STYLE = """
body{font-family:system-ui,Segoe UI,Helvetica,Arial,sans-serif;margin:0;color:#222;background:#fafafa}
main{max-width:1000px;margin:0 auto;padding:20px 24px}
h1{font-size:22px;margin:4px 0 14px}
.instructions p{margin:6px 0;line-height:1.45}
label.code{display:block;margin:16px 0 8px;font-weight:600}
input#rater{font-size:16px;padding:4px 8px;margin-left:8px;width:14em}
button{font-size:16px;padding:6px 18px;margin:10px 8px 10px 0;cursor:pointer;border-radius:4px;border:1px solid #557;background:#eef}
button:disabled{cursor:not-allowed;color:#999;border-color:#bbb;background:#f2f2f2}
.error{color:#b00020;min-height:1.2em}
#progress{color:#555;font-size:14px;margin:0 0 6px}
.prompt{font-size:17px;background:#fff;border-left:4px solid #557;padding:8px 12px;margin:6px 0 10px}
.stage{display:inline-block;background:#fff;border:1px solid #ddd}
video{display:block;max-width:100%;height:auto}
.sides{display:flex}.sides span{flex:1;text-align:center;font-weight:700;padding:4px 0;letter-spacing:.05em}
.small{color:#666;font-size:13px}
fieldset{border:1px solid #ddd;background:#fff;margin:10px 0;padding:8px 12px}
legend{font-weight:600;padding:0 4px}
fieldset label{margin-right:28px;font-size:16px;cursor:pointer}
fieldset.locked{opacity:.55}
textarea{width:100%;height:220px;font-family:monospace;font-size:12px}
"""

SCRIPT = r"""
(function () {
'use strict';
var data = JSON.parse(document.getElementById('study-data').textContent);
var RATER = /^[A-Za-z0-9_.-]{1,64}$/;
var byId = function (id) { return document.getElementById(id); };

function fnv1a(text) {
  var h = 0x811c9dc5;
  for (var i = 0; i < text.length; i++) { h ^= text.charCodeAt(i); h = Math.imul(h, 0x01000193) >>> 0; }
  return h >>> 0;
}
function mulberry32(a) {
  return function () {
    a = (a + 0x6D2B79F5) | 0;
    var t = Math.imul(a ^ (a >>> 15), 1 | a);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}
// The rater's order of the trials and the video (side) of each: motionkit.study.rater_order.
function plan(rater) {
  var rng = mulberry32(fnv1a(data.study_id + '\n' + rater));
  var n = data.trials.length, order = [], i;
  for (i = 0; i < n; i++) { order.push(i); }
  for (i = n - 1; i > 0; i--) {
    var j = Math.floor(rng() * (i + 1)), t = order[i]; order[i] = order[j]; order[j] = t;
  }
  var picks = data.trials.map(function () { return rng() < 0.5 ? 0 : 1; });
  return order.map(function (k) { return { trial: data.trials[k], video: data.trials[k].videos[picks[k]] }; });
}

var state = { rater: null, started: null, shown: [], index: 0, records: [], watched: false, opened: 0 };
var video = byId('video');

function now() { return new Date().toISOString(); }
function playedFraction() {
  var total = 0;
  for (var i = 0; i < video.played.length; i++) { total += video.played.end(i) - video.played.start(i); }
  return video.duration > 0 ? Math.min(1, total / video.duration) : 0;
}
function chosen(name) {
  var box = document.querySelector('input[name="q-' + name + '"]:checked');
  return box ? box.value : null;
}
function refresh() {
  var ready = data.questions.every(function (q) { return chosen(q.name) !== null; });
  byId('next').disabled = !ready;
  byId('next').textContent = state.index === state.shown.length - 1 ? 'Finish' : 'Next';
}
function lockQuestions(locked) {
  document.querySelectorAll('#questions fieldset').forEach(function (set) {
    set.classList.toggle('locked', locked);
    set.querySelectorAll('input').forEach(function (box) { box.disabled = locked; });
  });
  byId('watch-note').textContent = locked ? 'Watch the whole video once; then the questions open.' : '';
}
function buildQuestions() {
  var form = byId('questions');
  form.textContent = '';
  data.questions.forEach(function (q) {
    var set = document.createElement('fieldset'), legend = document.createElement('legend');
    set.dataset.question = q.name;
    legend.textContent = q.text;
    set.appendChild(legend);
    ['left', 'right'].forEach(function (side) {
      var label = document.createElement('label'), box = document.createElement('input');
      box.type = 'radio'; box.name = 'q-' + q.name; box.value = side;
      box.addEventListener('change', refresh);
      label.appendChild(box);
      label.appendChild(document.createTextNode(' ' + (side === 'left' ? 'Left' : 'Right')));
      set.appendChild(label);
    });
    form.appendChild(set);
  });
}
function showTrial() {
  var item = state.shown[state.index];
  byId('progress').textContent = 'Comparison ' + (state.index + 1) + ' of ' + state.shown.length;
  byId('prompt').textContent = item.trial.text ? 'Text: ' + item.trial.text : '';
  byId('prompt').hidden = !item.trial.text;
  state.watched = !data.require_watch;
  state.opened = Date.now();
  buildQuestions();
  lockQuestions(!state.watched);
  video.src = item.video;
  video.load();
  var playing = video.play();
  if (playing && playing.catch) { playing.catch(function () {}); }
  refresh();
  window.scrollTo(0, 0);
}
video.addEventListener('ended', function () {
  if (!state.watched) { state.watched = true; lockQuestions(false); refresh(); }
});
function record() {
  var item = state.shown[state.index], answers = {};
  data.questions.forEach(function (q) { answers[q.name] = chosen(q.name); });
  state.records.push({ trial: item.trial.trial, shown_as: state.index + 1, video: item.video,
                       answers: answers, watched: Math.round(playedFraction() * 1000) / 1000,
                       seconds_on_trial: Math.round((Date.now() - state.opened) / 100) / 10 });
}
function answersText() {
  return JSON.stringify({ format: 'motionkit-study-answers', version: 1, study_id: data.study_id,
                          rater: state.rater, started_utc: state.started, finished_utc: now(),
                          user_agent: navigator.userAgent, trials: state.records }, null, 1);
}
function finish() {
  video.pause();
  video.removeAttribute('src');
  video.load();
  byId('trial').hidden = true;
  byId('done').hidden = false;
  byId('answers-text').value = answersText();
}
byId('start').addEventListener('click', function () {
  var code = byId('rater').value.trim();
  if (!RATER.test(code)) {
    byId('rater-error').textContent = 'A rater code is 1-64 letters, digits, dots, dashes or underscores.';
    return;
  }
  state.rater = code; state.started = now(); state.shown = plan(code); state.index = 0;
  byId('welcome').hidden = true;
  byId('trial').hidden = false;
  showTrial();
});
byId('next').addEventListener('click', function (event) {
  event.preventDefault();
  if (byId('next').disabled) { return; }
  record();
  state.index += 1;
  if (state.index < state.shown.length) { showTrial(); } else { finish(); }
});
byId('download').addEventListener('click', function () {
  var blob = new Blob([byId('answers-text').value], { type: 'application/json' });
  var link = document.createElement('a');
  link.href = URL.createObjectURL(blob);
  link.download = 'answers-' + data.study_id + '-' + state.rater + '.json';
  document.body.appendChild(link);
  link.click();
  document.body.removeChild(link);
  setTimeout(function () { URL.revokeObjectURL(link.href); }, 10000);
  byId('download-note').textContent = 'Saved as ' + link.download + ' in your downloads folder.';
});
window.motionkitStudy = { plan: plan };
})();
"""
