// A smoke test of extension.js without VS Code (which cannot run headless
// here): the `vscode` module and the language client are stand-ins that
// record what the extension asks of them. It checks that activation starts
// `<showc.path> lsp` over stdio (no `--stdio` argument) for .show files,
// that the preview lens's command opens the URL it is given, that the
// restart command and a change of showc.path start a new server, and that a
// binary that cannot be started is said once per start with the path.
//
//   node test/smoke.js      (npm test)
'use strict';

const assert = require('assert');
const Module = require('module');
const path = require('path');

const calls = [];
const commands = {};
let configPath = '~/bin/showc';
let failStart = false;
let onConfig = null;

const vscode = {
    workspace: {
        getConfiguration: () => ({ get: () => configPath }),
        workspaceFolders: [{ uri: { fsPath: '/ws' } }],
        createFileSystemWatcher: (glob) => ({ glob }),
        onDidChangeConfiguration: (f) => {
            onConfig = f;
            return { dispose() {} };
        },
    },
    window: {
        createOutputChannel: () => ({ appendLine() {}, dispose() {} }),
        showErrorMessage: async (message) => {
            calls.push(['error', message]);
        },
    },
    commands: {
        registerCommand: (name, f) => {
            commands[name] = f;
            return { dispose() {} };
        },
        executeCommand: async (...args) => calls.push(['command', ...args]),
    },
    env: { openExternal: async (uri) => calls.push(['open', uri.toString()]) },
    Uri: { parse: (s) => ({ toString: () => s }) },
};

class LanguageClient {
    constructor(id, name, server, client) {
        calls.push(['client', server.command, server.args, server.transport, client.documentSelector.map((d) => d.language)]);
    }
    async start() {
        if (failStart) throw new Error('spawn ENOENT');
        calls.push(['start']);
    }
    async stop() {
        calls.push(['stop']);
    }
}

const load = Module._load;
Module._load = function (request, ...rest) {
    if (request === 'vscode') return vscode;
    if (request === 'vscode-languageclient/node') return { LanguageClient, RevealOutputChannelOn: { Never: 4 } };
    return load.call(this, request, ...rest);
};
const extension = require(path.join(__dirname, '..', 'extension.js'));
const home = require('os').homedir();

(async () => {
    await extension.activate({ subscriptions: [] });
    assert.deepStrictEqual(calls.shift(), ['client', path.join(home, 'bin/showc'), ['lsp'], undefined, ['show', 'show']]);
    assert.deepStrictEqual(calls.shift(), ['start']);
    assert.deepStrictEqual(calls.shift(), ['command', 'setContext', 'showc.serverStarted', true]);

    const url = 'http://127.0.0.1:8000/preview.html#t=12.5';
    await commands['showc.previewAt'](url);
    assert.deepStrictEqual(calls.shift(), ['open', url]);

    configPath = 'target/release/showc';
    await commands['showc.restartServer']();
    assert.deepStrictEqual(calls.shift(), ['stop']);
    assert.deepStrictEqual(calls.shift()[1], '/ws/target/release/showc');

    calls.length = 0;
    configPath = 'showc';
    failStart = true;
    onConfig({ affectsConfiguration: (k) => k === 'showc.path' });
    await new Promise((r) => setTimeout(r, 20));
    assert.deepStrictEqual(calls.shift(), ['stop']);
    assert.deepStrictEqual(calls.shift()[1], 'showc');
    const error = calls.shift();
    assert.strictEqual(error[0], 'error');
    assert.ok(error[1].includes('`showc lsp`') && error[1].includes('spawn ENOENT'), error[1]);
    assert.deepStrictEqual(calls, []);
    console.log('extension.js: activation, restart, showc.path and showc.previewAt behave');
})().catch((e) => {
    console.error(e);
    process.exit(1);
});
