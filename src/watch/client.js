/* showc watch's page client: put into the preview only as `showc watch`
   serves it (the file on disk has none). It listens for the builds at
   /__showc/events, lists the latest build's diagnostics over the page, and
   when a newer preview is in the folder reloads the page, carrying its
   time, camera and paused state in the URL fragment. */
(function () {
  'use strict';
  var PREVIEW = window.showcWatchPreview || 0;
  var api = { status: null, reloading: false };
  api.diagnostics = function () { return (api.status && api.status.diagnostics) || []; };
  window.showcWatch = api;

  var box = document.createElement('div');
  box.id = 'showc-watch';
  box.setAttribute('role', 'status');
  box.style.cssText = 'position:fixed;left:50%;transform:translateX(-50%);top:44px;z-index:10;max-width:min(90vw,60em);' +
    'max-height:40vh;overflow:auto;background:rgba(20,12,14,0.92);color:#f1e4e6;border:1px solid #c0394b;' +
    'border-radius:6px;padding:6px 10px;font:13px/1.4 ui-monospace,monospace;display:none';
  document.body.appendChild(box);

  function line(d) {
    var li = document.createElement('li');
    li.className = 'showc-diag ' + d.severity;
    li.style.color = d.severity === 'error' ? '#ff8a96' : (d.severity === 'warning' ? '#ffd27a' : '#bcd');
    var where = d.file ? d.file + (d.line ? ':' + d.line + (d.column ? ':' + d.column : '') : '') : '';
    li.textContent = d.severity + (d.code ? ' ' + d.code : '') + ': ' + d.message + (where ? ' (' + where + ')' : '');
    return li;
  }

  function render(s) {
    while (box.firstChild) box.removeChild(box.firstChild);
    var diags = s.diagnostics || [];
    if (!diags.length && !s.building) { box.style.display = 'none'; return; }
    var head = document.createElement('div');
    head.className = 'showc-head';
    var text = 'build ' + s.build;
    if (s.building) text += ' · rebuilding…';
    if (s.preview !== s.build && s.preview > 0) text += ' · showing the preview of build ' + s.preview;
    else if (s.preview === 0) text += ' · no preview yet';
    head.textContent = text;
    box.appendChild(head);
    var ol = document.createElement('ol');
    ol.style.cssText = 'margin:4px 0 0;padding-left:1.4em';
    diags.forEach(function (d) { ol.appendChild(line(d)); });
    box.appendChild(ol);
    box.style.display = 'block';
  }

  function reload() {
    if (api.reloading) return;
    api.reloading = true;
    var p = window.showcPreview;
    var frag = p && typeof p.fragment === 'function' ? p.fragment() : location.hash.replace(/^#/, '');
    try { history.replaceState(null, '', location.pathname + location.search + (frag ? '#' + frag : '')); }
    catch (e) { /* the reload keeps the old fragment */ }
    location.reload();
  }

  function apply(s) {
    api.status = s;
    render(s);
    if (s.preview > 0 && s.preview !== PREVIEW) reload();
  }

  if (window.EventSource) {
    var es = new EventSource('/__showc/events');
    es.onmessage = function (ev) {
      var s;
      try { s = JSON.parse(ev.data); } catch (e) { return; }
      apply(s);
    };
  } else {
    (function poll() {
      fetch('/__showc/status', { cache: 'no-store' }).then(function (r) { return r.json(); })
        .then(apply, function () {}).then(function () { setTimeout(poll, 1000); });
    })();
  }
})();
