// The showc extension: starts `showc lsp` (the language server that ships in
// the showc binary) over stdio for every .show file, and gives VS Code the
// two commands the server's features need:
//
//   showc.restartServer  "showc: Restart language server" (the palette), which
//                        also runs by itself when the setting showc.path changes;
//   showc.previewAt      what the server's code lens "preview at this keyframe"
//                        runs, with one argument, the preview's URL: it opens
//                        that URL, asking nothing.
//
// Highlighting needs none of this: it is the TextMate grammar the
// package.json contributes.
'use strict';

const os = require('os');
const path = require('path');
const vscode = require('vscode');
const { LanguageClient, RevealOutputChannelOn } = require('vscode-languageclient/node');

/** @type {LanguageClient | undefined} */
let client;
/** @type {vscode.OutputChannel | undefined} */
let output;

/** The binary `showc.path` names: `~` expanded, a relative path taken from the first workspace folder. */
function showcBinary() {
    const configured = (vscode.workspace.getConfiguration('showc').get('path') || 'showc').trim() || 'showc';
    let bin = configured;
    if (bin === '~' || bin.startsWith('~/')) {
        bin = path.join(os.homedir(), bin.slice(1));
    }
    const folders = vscode.workspace.workspaceFolders;
    if (bin.includes('/') && !path.isAbsolute(bin) && folders && folders.length > 0) {
        bin = path.join(folders[0].uri.fsPath, bin);
    }
    return bin;
}

function makeClient() {
    const command = showcBinary();
    // No `transport`: with TransportKind.stdio the client would append
    // `--stdio` to the arguments; showc lsp speaks on stdio as it is.
    const serverOptions = { command, args: ['lsp'] };
    const clientOptions = {
        documentSelector: [
            { scheme: 'file', language: 'show' },
            { scheme: 'untitled', language: 'show' },
        ],
        synchronize: {
            // Imported shows, meshes, drawings, fonts and soundtracks: the
            // server checks a show again when one of them changes on disk.
            fileEvents: vscode.workspace.createFileSystemWatcher(
                '**/*.{show,obj,stl,ply,svg,ttf,otf,mp3,wav,flac,ogg}',
            ),
        },
        outputChannel: output,
        revealOutputChannelOn: RevealOutputChannelOn.Never,
    };
    return new LanguageClient('showc', 'showc', serverOptions, clientOptions);
}

async function start() {
    client = makeClient();
    try {
        await client.start();
        await vscode.commands.executeCommand('setContext', 'showc.serverStarted', true);
    } catch (err) {
        const bin = showcBinary();
        const open = 'Open settings';
        const choice = await vscode.window.showErrorMessage(
            `showc: could not start the language server \`${bin} lsp\` (${err && err.message ? err.message : err}). ` +
                'Install showc (cargo install --path . in its repository) or set showc.path to the binary.',
            open,
        );
        if (choice === open) {
            await vscode.commands.executeCommand('workbench.action.openSettings', 'showc.path');
        }
    }
}

async function stop() {
    const old = client;
    client = undefined;
    if (old) {
        try {
            await old.stop();
        } catch (err) {
            // A server that never started, or already died: nothing to stop.
            if (output) output.appendLine(`showc: stopping the server: ${err && err.message ? err.message : err}`);
        }
    }
}

async function restart() {
    await stop();
    await start();
}

/** @param {vscode.ExtensionContext} context */
async function activate(context) {
    output = vscode.window.createOutputChannel('showc');
    context.subscriptions.push(output);
    context.subscriptions.push(vscode.commands.registerCommand('showc.restartServer', restart));
    context.subscriptions.push(
        vscode.commands.registerCommand('showc.previewAt', async (url) => {
            if (typeof url !== 'string' || url === '') {
                vscode.window.showErrorMessage('showc: the preview lens gave no URL to open.');
                return;
            }
            await vscode.env.openExternal(vscode.Uri.parse(url, true));
        }),
    );
    context.subscriptions.push(
        vscode.workspace.onDidChangeConfiguration((e) => {
            if (e.affectsConfiguration('showc.path')) {
                restart();
            }
        }),
    );
    await start();
}

function deactivate() {
    return stop();
}

module.exports = { activate, deactivate };
