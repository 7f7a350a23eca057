window.QG = (function () {
  var BOUND = '#d62728';
  function ax(i) { return i === 0 ? '' : String(i + 1); }
  function grid(rows, title, ylabels) {
    var L = { title: { text: title }, grid: { rows: rows, columns: 1, pattern: 'independent' },
              margin: { t: 50, r: 20, b: 45, l: 70 }, legend: { orientation: 'h', y: -0.08 } };
    for (var i = 0; i < rows; ++i) {
      L['yaxis' + ax(i)] = { title: { text: ylabels[i] } };
      L['xaxis' + ax(i)] = { matches: i ? 'x' : undefined };
    }
    L['xaxis' + ax(rows - 1)].title = { text: 't [s]' };
    return L;
  }
  function hline(t0, t1, val, name, i, color) {
    if (val === null || val === undefined || !isFinite(val)) return null;
    return { x: [t0, t1], y: [val, val], name: name, mode: 'lines', xaxis: 'x' + ax(i),
             yaxis: 'y' + ax(i), legendgroup: name, showlegend: false,
             line: { dash: 'dash', color: color || BOUND, width: 1.5 } };
  }
  return { ax: ax, grid: grid, hline: hline, BOUND: BOUND,
           AX: ['x (north)', 'y (west)', 'z (up)'],
           cfg: { responsive: true, displaylogo: false } };
})();
