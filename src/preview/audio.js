/* showc preview: the soundtrack, kept in step with the player. Included
   only in a page whose show has music; it reads the player's clock
   (window.showcPreview.time()), whether it plays (the play button) and its
   speed (the speed list) every frame, and moves the <audio> element to
   match: playing, paused, sought, faster or slower. */
(function () {
  'use strict';
  var A = JSON.parse(document.getElementById('showc-audio-meta').textContent);
  var el = document.getElementById('showc-audio');
  var api = window.showcPreview;
  if (!el || !api) return;
  /* A browser may refuse to start sound before the page is touched: then
     wait for a click or a key, and try again. */
  var blocked = false;
  function unblock() { blocked = false; }
  window.addEventListener('pointerdown', unblock, true);
  window.addEventListener('keydown', unblock, true);
  /* A track sought or started while the show plays is heard a moment
     later (measured in Chromium: about 0.1 s), by which time the show has
     moved on by that moment times the speed; at 2x and above that alone is
     more than the 0.15 s allowed, and a track always sought again would
     stutter. So a seek or a start aims ahead by the delay, learnt from the
     drift seen once the track has settled after the one before (at most
     0.5 s; a drift too large to be the delay, a seek of the user's, teaches
     nothing); the drift is not judged while a seek is under way or
     settling (0.3 s); and once after each start or seek, a track more than
     0.04 s off is aimed again with what was learnt. */
  var lead = 0, settle = 0, judged = true, refine = 0;
  function step(frame) {
    var playing = document.getElementById('play').textContent === 'pause';
    var speed = +document.getElementById('speed').value || 1;
    var now = performance.now();
    /* The player's clock is as of this frame's start, the track's as of
       now: on a busy machine, drawing the frame before may take a tenth of
       a second, which the show has moved on by since. */
    var t = api.time() - A.start + (playing ? speed * Math.max(0, now - frame) / 1000 : 0);
    var end = isFinite(el.duration) ? el.duration : A.duration;
    var inside = t >= 0 && t < end;
    var aimed = Math.min(end, t + lead * speed);
    if (el.playbackRate !== speed) el.playbackRate = speed;
    if (playing && inside) {
      if (el.paused) {
        if (!el.ended && !blocked) {
          el.currentTime = aimed;
          var p = el.play();
          if (p && p.catch) p.catch(function () { blocked = true; });
          settle = now + 300; judged = false; refine = 1;
        } else if (Math.abs(el.currentTime - t) > 0.15) {
          el.currentTime = t;
        }
      } else if (!el.seeking && now >= settle) {
        var drift = el.currentTime - t, again = false;
        if (!judged) {
          if (Math.abs(drift) <= 0.5 * speed) lead = Math.min(0.5, Math.max(0, lead - drift / speed));
          judged = true;
          if (refine > 0 && Math.abs(drift) > 0.04) { refine--; again = true; }
        }
        if (again || Math.abs(drift) > 0.15) {
          if (!again) refine = 1;
          el.currentTime = Math.min(end, t + lead * speed);
          settle = now + 300; judged = false;
        }
      }
    } else {
      if (!el.paused) el.pause();
      var c = Math.min(Math.max(0, t), end);
      if (Math.abs(el.currentTime - c) > 0.001) el.currentTime = c;
    }
    requestAnimationFrame(step);
  }
  /* For tools and tests: where the track is. */
  api.audio = function () {
    return { start: A.start, name: A.name, mime: A.mime, currentTime: el.currentTime, paused: el.paused,
      playbackRate: el.playbackRate };
  };
  api.ready.then(function () { requestAnimationFrame(step); });
})();
