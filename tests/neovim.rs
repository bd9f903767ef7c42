//! A second real client of `showc lsp`: Debian's Neovim (0.7), headless,
//! configured with nothing but the book's settings (the `init.lua` block of
//! `book/src/editors.md`, read from the chapter so that what the book says
//! is what is tested), opens a show with an unknown unit and must receive
//! showc's diagnostic, with its code, on the line and column `showc check`
//! puts it (after letters outside ASCII, which Neovim 0.7 counts in UTF-16);
//! then the unit is corrected in the buffer, unsaved, and the diagnostic
//! must go (the edit reached the server as it was typed).
//!
//! Skips with a message when no `nvim` is on the PATH, unless
//! `SHOWC_REQUIRE_NVIM` is set (`.ci/run` sets it once
//! `scripts/install-test-deps.sh` has installed Neovim): then it fails.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// How long Neovim may take to start the server and receive the diagnostic.
const DEADLINE: Duration = Duration::from_secs(120);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `nvim` on the PATH, if any.
fn nvim() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join("nvim")).find(|p| p.is_file())
}

/// The fenced block right after the hidden comment `<!-- file: NAME -->`.
fn book_block(chapter: &str, name: &str) -> String {
    let path = root().join("book/src").join(chapter);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let marker = format!("<!-- file: {name} -->");
    let at = text.find(&marker).unwrap_or_else(|| panic!("{chapter} has no block marked {marker}"));
    let rest = &text[at + marker.len()..];
    let open = rest.find("```").unwrap_or_else(|| panic!("{marker}: no block after it"));
    let body = &rest[open..];
    let first = body.find('\n').unwrap_or(0);
    let end = body[first..].find("\n```").unwrap_or_else(|| panic!("{marker}: the block is not closed"));
    body[first + 1..first + end + 1].to_string()
}

/// The show the editor opens: an unknown unit (`meters`) on line 7, after
/// a label with letters outside ASCII (`é`, `²`: two bytes each in UTF-8,
/// one unit each in UTF-16), so that a column in the wrong encoding shows.
const SHOW: &str = "// A show with a typo in a unit.
import std::vehicles::show_drone
import std::shapes::sphere

show \"Typo\" {
    fleet 4 × show_drone
    at 0 s \"Café ²\" hold 5 s { sphere(radius: 3 meters) at (0 m, 0 m, 10 m) }
}
";

/// The line the unit is on, as the editor shows it after the correction.
const CORRECTED: &str = "    at 0 s \"Café ²\" hold 5 s { sphere(radius: 3 m) at (0 m, 0 m, 10 m) }";

/// What the test runs in Neovim after the show is open: wait for the
/// diagnostics (or for the client to stop), write them (and the clients
/// and filetype) as JSON, quit.
const HARNESS: &str = r#"
local out = os.getenv("SHOWC_NVIM_OUT")
-- A client that stopped (a server that exited) ends the wait early.
local function alive()
  for id = 1, 8 do
    if vim.lsp.get_client_by_id(id) then return true end
  end
  return false
end
local got = vim.wait(100000, function() return #vim.diagnostic.get(0) > 0 or not alive() end, 50)
got = #vim.diagnostic.get(0) > 0
local diagnostics = {}
for _, d in ipairs(vim.diagnostic.get(0)) do
  table.insert(diagnostics, { code = d.code, lnum = d.lnum, col = d.col, message = d.message, severity = d.severity })
end
-- As the designer would: the unit corrected in the buffer (not saved),
-- and the diagnostic must go.
local cleared = false
if got then
  local n = diagnostics[1].lnum
  local line = vim.api.nvim_buf_get_lines(0, n, n + 1, false)[1]
  local s, e = line:find("meters", 1, true)
  vim.api.nvim_buf_set_text(0, n, s - 1, n, e, { "m" })
  cleared = vim.wait(60000, function()
    for _, d in ipairs(vim.diagnostic.get(0)) do
      if d.code == "showc::units::unknown" then return false end
    end
    return true
  end, 50)
end
local clients = {}
for _, c in pairs(vim.lsp.get_active_clients()) do
  table.insert(clients, c.name)
end
local f = assert(io.open(out, "w"))
f:write(vim.fn.json_encode({
  got = got, diagnostics = diagnostics, cleared = cleared, alive = alive(), clients = clients,
  filetype = vim.bo.filetype,
  text = vim.api.nvim_buf_get_lines(0, 6, 7, false)[1],
}))
f:close()
vim.cmd("qall!")
"#;

/// `showc check --format json`'s first diagnostic: its code, its line and
/// its first byte.
fn check_says(showc: &Path, file: &Path) -> (String, u64, usize) {
    let out = Command::new(showc)
        .args(["--format", "json", "check"])
        .arg(file)
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", showc.display()));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let first = stderr.lines().find(|l| l.starts_with('{')).unwrap_or_else(|| panic!("check printed {stderr}"));
    let d: Value = serde_json::from_str(first).unwrap_or_else(|e| panic!("{first}: {e}"));
    let start = d["span"]["start"].as_u64().and_then(|b| usize::try_from(b).ok()).unwrap_or_default();
    (d["code"].as_str().unwrap_or_default().to_string(), d["line"].as_u64().unwrap_or_default(), start)
}

#[test]
fn neovim_with_the_books_settings_receives_the_diagnostic() {
    let Some(nvim) = nvim() else {
        let why = "no nvim on the PATH; scripts/install-test-deps.sh installs Debian's neovim";
        assert!(std::env::var_os("SHOWC_REQUIRE_NVIM").is_none(), "SHOWC_REQUIRE_NVIM is set, but {why}");
        eprintln!("skipped neovim_with_the_books_settings_receives_the_diagnostic: {why}");
        return;
    };
    let showc = PathBuf::from(env!("CARGO_BIN_EXE_showc"));
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let init = dir.path().join("init.lua");
    std::fs::write(&init, book_block("editors.md", "init.lua")).unwrap_or_else(|e| panic!("{e}"));
    let harness = dir.path().join("harness.lua");
    std::fs::write(&harness, HARNESS).unwrap_or_else(|e| panic!("{e}"));
    let show = dir.path().join("typo.show");
    std::fs::write(&show, SHOW).unwrap_or_else(|e| panic!("{e}"));
    let out = dir.path().join("result.json");

    let (code, line, start) = check_says(&showc, &show);
    assert_eq!(code, "showc::units::unknown", "the show's mistake is not the one this test is about");
    assert_eq!(line, 7);
    // Neovim's column is a byte of the line, whatever the server's encoding.
    let line_start = SHOW[..start].rfind('\n').map_or(0, |i| i + 1);
    let col = start - line_start;
    assert!(
        SHOW[line_start..start].len() > SHOW[line_start..start].chars().count(),
        "no letter outside ASCII before it"
    );

    // The book's settings run `showc lsp` from the PATH, as a reader's
    // editor would: the binary under test comes first on it. HOME and the
    // XDG folders are the temporary folder's, so that Neovim's log and
    // state stay there.
    let bin_dir = showc.parent().unwrap_or_else(|| panic!("{}", showc.display()));
    let path = std::env::join_paths(
        std::iter::once(bin_dir.to_path_buf())
            .chain(std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let home = dir.path().join("home");
    std::fs::create_dir_all(&home).unwrap_or_else(|e| panic!("{e}"));
    let mut child = Command::new(&nvim)
        .arg("--headless")
        .arg("--clean")
        .arg("-u")
        .arg(&init)
        .arg(&show)
        .arg("-c")
        .arg(format!("luafile {}", harness.display()))
        .current_dir(dir.path())
        .env("PATH", path)
        .env("HOME", &home)
        .env("XDG_CONFIG_HOME", home.join(".config"))
        .env("XDG_CACHE_HOME", home.join(".cache"))
        .env("XDG_STATE_HOME", home.join(".local/state"))
        .env("XDG_DATA_HOME", home.join(".local/share"))
        .env("SHOWC_NVIM_OUT", &out)
        .env("SHOWC_CACHE", "off")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{}: {e}", nvim.display()));
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap_or_else(|e| panic!("{e}")) {
            break s;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("Neovim did not finish within {DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut stderr);
    }
    let log = std::fs::read_to_string(home.join(".cache/nvim/lsp.log")).unwrap_or_default();
    let text = std::fs::read_to_string(&out)
        .unwrap_or_else(|e| panic!("Neovim wrote no result ({e}); exit {status}; stderr: {stderr}\nlsp.log:\n{log}"));
    let result: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
    assert_eq!(result["filetype"], "show", "the book's settings did not make the file a show: {result}");
    assert!(
        result["clients"].as_array().is_some_and(|c| c.iter().any(|n| n == "showc")),
        "no showc client attached: {result}\nlsp.log:\n{log}"
    );
    assert_eq!(result["got"], true, "no diagnostic arrived within the wait: {result}\nlsp.log:\n{log}");
    let diagnostics = result["diagnostics"].as_array().cloned().unwrap_or_default();
    let found = diagnostics.iter().find(|d| d["code"] == code.as_str());
    let Some(d) = found else { panic!("no {code} among {diagnostics:?}") };
    // Neovim's lines are 0-based; showc's 1-based.
    assert_eq!(d["lnum"].as_u64(), Some(line - 1), "{d}");
    assert_eq!(d["col"].as_u64(), u64::try_from(col).ok(), "the column, in bytes of the line: {d}");
    assert!(d["message"].as_str().is_some_and(|m| m.contains("meters")), "{d}");
    assert_eq!(d["severity"], 1, "an error is Neovim's severity 1: {d}");
    // The edit in the buffer, sent as you type, cleared it.
    assert_eq!(result["text"], CORRECTED, "{result}");
    assert_eq!(result["cleared"], true, "the corrected unit's diagnostic stayed: {result}\nlsp.log:\n{log}");
    // Cleared by the server's answer, not by its exit.
    assert_eq!(result["alive"], true, "the server stopped: {result}\nlsp.log:\n{log}");
}
