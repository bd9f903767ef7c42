#!/usr/bin/env node
// The .show TextMate grammar run by a real TextMate engine: vscode-textmate,
// the tokenizer of VS Code, on vscode-oniguruma, the Oniguruma regex engine
// it uses (compiled to WebAssembly).
//
//   node render.js --check
//       compiles every regex of ../show.tmLanguage.json (a regex Oniguruma
//       refuses fails, naming its rule), then tokenizes every shipped show
//       (shows/, stdlib/) and fails if any token of them is scoped invalid.*
//       (an unknown unit, a bad escape or colour), which the compiler accepts
//       in none of them, nor in the book's examples that compile (which must
//       also close every rule they open).
//   node render.js --html OUT.html SHOW.show[:FIRST-LAST]...
//       writes each SHOW's lines (FIRST to LAST, else all), highlighted with
//       the grammar and coloured after VS Code's default dark theme (Dark+),
//       as editor panes side by side on one HTML page.
//
// Needs `npm install` in this folder once; nothing here runs in CI.
'use strict';

const fs = require('fs');
const path = require('path');
const vsctm = require('vscode-textmate');
const oniguruma = require('vscode-oniguruma');

const ROOT = path.resolve(__dirname, '..', '..', '..');
const GRAMMAR = path.resolve(__dirname, '..', 'show.tmLanguage.json');

async function engine() {
    const wasm = fs.readFileSync(require.resolve('vscode-oniguruma/release/onig.wasm')).buffer;
    await oniguruma.loadWASM(wasm);
    return {
        createOnigScanner: (sources) => new oniguruma.OnigScanner(sources),
        createOnigString: (s) => new oniguruma.OnigString(s),
    };
}

// Every regex of the grammar with where it is, for the compile check.
function regexes(node, where, out) {
    if (Array.isArray(node)) {
        node.forEach((n, i) => regexes(n, `${where}[${i}]`, out));
    } else if (node && typeof node === 'object') {
        for (const [k, v] of Object.entries(node)) {
            if (['match', 'begin', 'end', 'while'].includes(k) && typeof v === 'string') {
                out.push([`${where}.${k}`, v]);
            } else {
                regexes(v, `${where}.${k}`, out);
            }
        }
    }
    return out;
}

async function load() {
    const onigLib = engine();
    const registry = new vsctm.Registry({
        onigLib,
        loadGrammar: async (scope) => {
            if (scope !== 'source.show') return null;
            const text = fs.readFileSync(GRAMMAR, 'utf8');
            return vsctm.parseRawGrammar(text, GRAMMAR);
        },
    });
    const grammar = await registry.loadGrammar('source.show');
    return { grammar, lib: await onigLib };
}

function tokenize(grammar, text) {
    const lines = text.split(/\r?\n/);
    let state = vsctm.INITIAL;
    const out = [];
    for (const line of lines) {
        const r = grammar.tokenizeLine(line, state);
        out.push(r.tokens.map((t) => ({ text: line.slice(t.startIndex, t.endIndex), scopes: t.scopes })));
        state = r.ruleStack;
    }
    return out;
}

function bookChapters(dir) {
    const out = [];
    for (const e of fs.readdirSync(dir, { withFileTypes: true })) {
        const p = path.join(dir, e.name);
        if (e.isDirectory()) out.push(...bookChapters(p));
        else if (e.name.endsWith('.md')) out.push(p);
    }
    return out.sort();
}

function showFiles(dir) {
    const out = [];
    for (const e of fs.readdirSync(dir, { withFileTypes: true })) {
        const p = path.join(dir, e.name);
        if (e.isDirectory()) out.push(...showFiles(p));
        else if (e.name.endsWith('.show')) out.push(p);
    }
    return out.sort();
}

async function check() {
    const { grammar, lib } = await load();
    const raw = JSON.parse(fs.readFileSync(GRAMMAR, 'utf8'));
    let failed = 0;
    const all = regexes(raw, '$', []);
    for (const [where, re] of all) {
        try {
            lib.createOnigScanner([re]).dispose();
        } catch (e) {
            console.error(`${where}: Oniguruma refuses ${JSON.stringify(re)}: ${e.message}`);
            failed++;
        }
    }
    console.log(`${all.length} regexes compiled by Oniguruma, ${failed} refused`);
    const files = [...showFiles(path.join(ROOT, 'shows')), ...showFiles(path.join(ROOT, 'stdlib'))];
    let lines = 0;
    for (const f of files) {
        const toks = tokenize(grammar, fs.readFileSync(f, 'utf8'));
        toks.forEach((line, i) => {
            lines++;
            for (const t of line) {
                const bad = t.scopes.find((s) => s.startsWith('invalid.'));
                if (bad) {
                    console.error(`${path.relative(ROOT, f)}:${i + 1}: ${JSON.stringify(t.text)} is ${bad}`);
                    failed++;
                }
            }
        });
    }
    console.log(`${files.length} shipped .show files (shows/, stdlib/; ${lines} lines) tokenized, ${failed} failures`);
    // The book's examples that compile: no invalid token, every rule closed.
    let blocks = 0;
    for (const f of bookChapters(path.join(ROOT, 'book', 'src'))) {
        const text = fs.readFileSync(f, 'utf8');
        for (const m of text.matchAll(/```show\n([\s\S]*?)\n```/g)) {
            if (!m[1].startsWith('// expect: ok')) continue;
            blocks++;
            const where = `${path.relative(ROOT, f)}:${text.slice(0, m.index).split('\n').length}`;
            let state = vsctm.INITIAL;
            for (const line of m[1].split('\n')) {
                const r = grammar.tokenizeLine(line, state);
                state = r.ruleStack;
                const bad = r.tokens.flatMap((t) => t.scopes).find((s) => s.startsWith('invalid.'));
                if (bad) {
                    console.error(`${where}: ${JSON.stringify(line)} has ${bad}`);
                    failed++;
                }
            }
            if (state.depth > 1) {
                console.error(`${where}: the block leaves a rule open`);
                failed++;
            }
        }
    }
    console.log(`${blocks} book examples that compile tokenized, ${failed} failures`);
    process.exit(failed === 0 ? 0 : 1);
}

// After VS Code's Dark+ theme: the first selector that is a prefix of the
// innermost scope that any selector matches (the longest such selector wins).
const THEME = [
    ['comment', '#6A9955'],
    ['punctuation.definition.comment', '#6A9955'],
    ['string', '#CE9178'],
    ['constant.character.escape', '#D7BA7D'],
    ['constant.numeric', '#B5CEA8'],
    ['keyword.other.unit', '#B5CEA8'],
    ['constant.language', '#569CD6'],
    ['constant.other.color', '#CE9178'],
    ['keyword', '#569CD6'],
    ['keyword.control', '#C586C0'],
    ['keyword.operator', '#D4D4D4'],
    ['keyword.operator.logical', '#569CD6'],
    ['storage', '#569CD6'],
    ['storage.type', '#569CD6'],
    ['entity.name.function', '#DCDCAA'],
    ['support.function', '#DCDCAA'],
    ['entity.name.type', '#4EC9B0'],
    ['entity.other.inherited-class', '#4EC9B0'],
    ['entity.name.namespace', '#4EC9B0'],
    ['entity.name.tag', '#569CD6'],
    ['entity.name.label', '#C8C8C8'],
    ['support.type.property-name', '#9CDCFE'],
    ['support.constant', '#4FC1FF'],
    ['variable', '#9CDCFE'],
    ['variable.other.constant', '#4FC1FF'],
    ['variable.parameter', '#9CDCFE'],
    ['invalid', '#F44747'],
];
const FOREGROUND = '#D4D4D4';
const BACKGROUND = '#1E1E1E';

function colour(scopes) {
    for (let i = scopes.length - 1; i >= 0; i--) {
        const s = scopes[i];
        let best = null;
        for (const [sel, c] of THEME) {
            if ((s === sel || s.startsWith(sel + '.')) && (!best || sel.length > best[0].length)) best = [sel, c];
        }
        if (best) return best[1];
    }
    return FOREGROUND;
}

function escapeHtml(s) {
    return s.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;');
}

// One editor pane: a file's lines FIRST..LAST, numbered, each token coloured.
function pane(grammar, spec) {
    const m = /^(.*?)(?::(\d+)-(\d+))?$/.exec(spec);
    const file = path.resolve(m[1]);
    const toks = tokenize(grammar, fs.readFileSync(file, 'utf8'));
    while (toks.length > 1 && toks[toks.length - 1].length === 0) toks.pop();
    const from = m[2] ? Number(m[2]) : 1;
    const to = m[3] ? Math.min(Number(m[3]), toks.length) : toks.length;
    const rows = [];
    for (let i = from; i <= to; i++) {
        const cells = toks[i - 1]
            .map((t) => `<span style="color:${colour(t.scopes)}" title="${t.scopes.join(' ')}">${escapeHtml(t.text)}</span>`)
            .join('');
        rows.push(`<div><span class="n">${i}</span>${cells}</div>`);
    }
    return `<div class="pane"><div class="bar"><span class="tab">${escapeHtml(path.basename(file))}</span></div>
<pre>${rows.join('')}</pre></div>`;
}

async function html(out, specs) {
    const { grammar } = await load();
    const panes = specs.map((s) => pane(grammar, s));
    const page = `<!doctype html>
<html><head><meta charset="utf-8"><title>.show highlighting</title>
<style>
body { margin: 0; background: ${BACKGROUND}; color: ${FOREGROUND}; display: flex; }
.pane { flex: none; padding-right: 24px; border-right: 1px solid #444444; }
.pane:last-child { flex: 1; border-right: none; }
.bar { background: #252526; }
.tab { font: 13px sans-serif; color: #FFFFFF; background: ${BACKGROUND}; padding: 8px 16px;
       border-top: 1px solid #007ACC; display: inline-block; }
pre { margin: 0; padding: 8px 0; font: 14px/19px "DejaVu Sans Mono", monospace; white-space: pre; overflow: hidden; }
.n { display: inline-block; width: 2.5em; margin-right: 1.5em; text-align: right; color: #858585; }
</style></head>
<body>${panes.join('\n')}</body></html>
`;
    fs.writeFileSync(out, page);
}

const args = process.argv.slice(2);
if (args[0] === '--check') {
    check().catch((e) => { console.error(e); process.exit(1); });
} else if (args[0] === '--html' && args.length >= 3) {
    html(args[1], args.slice(2)).catch((e) => { console.error(e); process.exit(1); });
} else {
    console.error('usage: render.js --check | --html OUT.html SHOW.show[:FIRST-LAST]...');
    process.exit(2);
}
