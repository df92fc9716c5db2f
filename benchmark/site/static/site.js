// hintbench site: sortable and filterable tables, in plain JavaScript, no dependencies.
// Without JavaScript every table is still complete, in its default order.
// Filters live in the page's address (?model=...&preset=...), so a filtered view can be linked.
(function () {
  "use strict";

  function cellValue(row, index, type) {
    var cell = row.cells[index];
    if (!cell) { return type === "num" ? -Infinity : ""; }
    var raw = cell.hasAttribute("data-sort") ? cell.getAttribute("data-sort") : cell.textContent.trim();
    if (type === "num") {
      var v = parseFloat(raw);
      return isNaN(v) ? -Infinity : v;
    }
    return raw.toLowerCase();
  }

  // The first click sorts a column in its natural direction: descending for most numbers
  // (S%, SPL: higher is better), ascending for text and for columns marked
  // data-sort-first="asc" (rank); the next click reverses it. N and PL are means over the
  // successes only, so their columns carry no data-type and are never sorted on.
  function firstDirection(header, type) {
    var declared = header.getAttribute("data-sort-first");
    if (declared) { return declared; }
    return type === "num" ? "desc" : "asc";
  }

  function sortTable(table, index, type, header) {
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    var current = header.getAttribute("aria-sort");
    var descending = current === null ? firstDirection(header, type) === "desc"
      : current !== "descending";
    rows.forEach(function (r, i) { r.dataset.order = r.dataset.order || String(i); });
    rows.sort(function (a, b) {
      var x = cellValue(a, index, type), y = cellValue(b, index, type);
      if (x < y) { return descending ? 1 : -1; }
      if (x > y) { return descending ? -1 : 1; }
      return Number(a.dataset.order) - Number(b.dataset.order);
    });
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th) { th.removeAttribute("aria-sort"); });
    header.setAttribute("aria-sort", descending ? "descending" : "ascending");
    rows.forEach(function (r) { body.appendChild(r); });
  }

  function makeSortable(table) {
    if (!table.tHead || !table.tBodies.length) { return; }
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th, index) {
      var type = th.getAttribute("data-type");
      if (!type || th.colSpan > 1) { return; }
      var button = document.createElement("button");
      button.type = "button";
      button.className = "sort";
      while (th.firstChild) { button.appendChild(th.firstChild); }
      th.appendChild(button);
      button.addEventListener("click", function () { sortTable(table, index, type, th); });
    });
  }

  function wantedFilters(form) {
    var wanted = {};
    Array.prototype.forEach.call(form.querySelectorAll("select[data-filter]"), function (s) {
      if (s.value) { wanted[s.getAttribute("data-filter")] = s.value; }
    });
    return wanted;
  }

  function applyFilters(form) {
    var wanted = wantedFilters(form);
    var shown = 0, total = 0;
    Array.prototype.forEach.call(document.querySelectorAll("table.filterable"), function (table) {
      Array.prototype.forEach.call(table.tBodies[0].rows, function (row) {
        if (!row.hasAttribute("data-status")) { return; }
        total += 1;
        var ok = Object.keys(wanted).every(function (key) {
          return (row.getAttribute("data-" + key) || "") === wanted[key];
        });
        row.hidden = !ok;
        if (ok) { shown += 1; }
      });
    });
    var out = form.querySelector("#shown");
    if (out) { out.textContent = shown + " of " + total + " rows shown"; }
  }

  function readAddress(form) {
    var params = new URLSearchParams(window.location.search);
    Array.prototype.forEach.call(form.querySelectorAll("select[data-filter]"), function (s) {
      var value = params.get(s.getAttribute("data-filter"));
      if (value !== null && Array.prototype.some.call(s.options, function (o) { return o.value === value; })) {
        s.value = value;
      }
    });
  }

  function writeAddress(form) {
    var wanted = wantedFilters(form);
    var params = new URLSearchParams();
    Object.keys(wanted).sort().forEach(function (key) { params.set(key, wanted[key]); });
    var query = params.toString();
    var address = window.location.pathname + (query ? "?" + query : "") + window.location.hash;
    try { window.history.replaceState(null, "", address); } catch (e) { /* file:// in some browsers */ }
  }

  document.addEventListener("DOMContentLoaded", function () {
    Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), makeSortable);
    var form = document.getElementById("filters");
    if (form) {
      form.hidden = false;
      readAddress(form);
      form.addEventListener("change", function () { applyFilters(form); writeAddress(form); });
      form.addEventListener("submit", function (e) { e.preventDefault(); });
      applyFilters(form);
    }
  });
}());
