//! External models: a user command run once per sample (study files' `[model] kind =
//! "command"`), the fork interface of Dakota's `analysis_driver`: parameters file in, results
//! file out.
//!
//! Each evaluation runs in its own working directory, `work/sample-<index>/` under the results
//! directory (a temporary directory for a plan): the parameters are written there as a file
//! (JSON `{"name": value}` or `name value` lines) and passed as environment variables
//! (`PAQUAD_PARAM_<NAME>`); the command runs there in its own process group, with a timeout
//! after which the whole group is killed; the responses are read back from the results file
//! (JSON `{"name": value}` or `name value` lines). A nonzero exit, a timeout, a missing or
//! malformed results file, a missing response or a value that is not finite is an
//! [`EvalError`] naming the exit status and the last lines of the command's stderr; the working
//! directory is kept then, and removed after a success unless `keep_workdirs = true`.
//! `docs/study-file.md` documents the fields and the file formats.

use std::io::Read;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

use super::{
    check_finite, BuildContext, EvalError, KnownParameters, Model, ModelConfigError, ModelContext, ModelKind,
    ModelSetup, ParameterInfo,
};

/// Set by [`interrupt`]: every running command's process group is killed and no new command
/// starts.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Stop every command of this process: the running ones have their process group killed
/// (SIGKILL) within a few milliseconds and their samples fail with "interrupted", which the
/// study does not record when it is being stopped (so that a resume evaluates them again); no
/// new command starts. One atomic store, safe to call from a signal handler (the binary calls
/// it on Ctrl-C and SIGTERM, whose own process group the commands do not share).
pub fn interrupt() {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
}

fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst)
}

/// The format of the parameters file or of the results file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FileFormat {
    /// A JSON object `{"name": value, ...}`.
    Json,
    /// One `name value` pair per line (Dakota-like; in a results file `value name` is read too,
    /// and `#` starts a comment).
    Text,
}

/// `[model] kind = "command"`.
pub struct CommandKind;

/// The command model's `[model]` table as serde reads it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCommandModel {
    #[allow(dead_code)]
    kind: String,
    command: Option<Vec<String>>,
    responses: Option<Vec<String>>,
    parameters_file: Option<String>,
    parameters_format: Option<FileFormat>,
    results_file: Option<String>,
    results_format: Option<FileFormat>,
    timeout: Option<f64>,
    keep_workdirs: Option<bool>,
}

/// A validated command `[model]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandSetup {
    /// Program and arguments (`{study_dir}` replaced by the study file's directory; a program
    /// path with a slash resolved from it).
    pub command: Vec<String>,
    /// Response names, in the order of the response vector.
    pub responses: Vec<String>,
    /// Name of the parameters file in the working directory.
    pub parameters_file: String,
    /// Its format.
    pub parameters_format: FileFormat,
    /// Name of the results file the command writes in the working directory.
    pub results_file: String,
    /// Its format.
    pub results_format: FileFormat,
    /// Per-sample wall-time limit, s (None: none).
    pub timeout: Option<f64>,
    /// Keep the working directories of successful samples.
    pub keep_workdirs: bool,
    /// The study file's directory (absolute).
    pub study_dir: PathBuf,
}

fn file_name(key: &str, v: Option<String>, default: &str) -> Result<String, ModelConfigError> {
    let v = v.unwrap_or_else(|| default.to_string());
    if v.is_empty() || v.contains('/') || v == "." || v == ".." {
        return Err(ModelConfigError::model(key, format!("must be a plain file name (no slash), got {v:?}")));
    }
    Ok(v)
}

/// Is `program` (no slash) an executable on PATH?
fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").map(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file())).unwrap_or(false)
}

impl ModelKind for CommandKind {
    fn name(&self) -> &'static str {
        "command"
    }

    fn parse(&self, study_text: &str, ctx: &ModelContext) -> Result<Box<dyn ModelSetup>, ModelConfigError> {
        let raw: RawCommandModel = super::model_table(study_text)?;
        let study_dir = if ctx.study_dir.as_os_str().is_empty() { PathBuf::from(".") } else { ctx.study_dir.clone() };
        let study_dir = std::fs::canonicalize(&study_dir).unwrap_or(study_dir);
        let dir_text = study_dir.display().to_string();
        let mut command: Vec<String> = match raw.command {
            Some(c) if !c.is_empty() && !c[0].is_empty() => {
                c.iter().map(|a| a.replace("{study_dir}", &dir_text)).collect()
            }
            _ => {
                return Err(ModelConfigError::model(
                    "command",
                    "needs the program and its arguments, e.g. command = [\"python3\", \"{study_dir}/model.py\"]",
                ))
            }
        };
        if command[0].contains('/') {
            let p = Path::new(&command[0]);
            let p = if p.is_absolute() { p.to_path_buf() } else { study_dir.join(p) };
            if !p.is_file() {
                return Err(ModelConfigError::model(
                    "command",
                    format!("program {:?} not found ({})", command[0], p.display()),
                ));
            }
            command[0] = p.display().to_string();
        } else if !on_path(&command[0]) {
            return Err(ModelConfigError::model("command", format!("program {:?} not found on PATH", command[0])));
        }
        let responses = match raw.responses {
            Some(r) if !r.is_empty() => r,
            _ => return Err(ModelConfigError::model("responses", "needs the response names, e.g. [\"y\"]")),
        };
        for (i, r) in responses.iter().enumerate() {
            if r.is_empty() || r.chars().any(char::is_whitespace) {
                return Err(ModelConfigError::model("responses", format!("a name without spaces, got {r:?}")));
            }
            if responses[..i].contains(r) {
                return Err(ModelConfigError::model("responses", format!("duplicate response {r:?}")));
            }
        }
        let timeout = match raw.timeout {
            Some(t) if !(t.is_finite() && t > 0.0) => {
                return Err(ModelConfigError::model("timeout", format!("must be > 0 s, got {t}")))
            }
            t => t,
        };
        let parameters_file = file_name("parameters_file", raw.parameters_file, "params.json")?;
        let results_file = file_name("results_file", raw.results_file, "results.json")?;
        if parameters_file == results_file {
            return Err(ModelConfigError::model("results_file", "must differ from parameters_file"));
        }
        Ok(Box::new(CommandSetup {
            command,
            responses,
            parameters_format: raw.parameters_format.unwrap_or(FileFormat::Json),
            results_format: raw.results_format.unwrap_or(FileFormat::Json),
            parameters_file,
            results_file,
            timeout,
            keep_workdirs: raw.keep_workdirs.unwrap_or(false),
            study_dir,
        }))
    }
}

impl ModelSetup for CommandSetup {
    fn kind(&self) -> &'static str {
        "command"
    }

    fn response_names(&self) -> Vec<String> {
        self.responses.clone()
    }

    /// Any name: the command receives whatever the study varies.
    fn known_parameters(&self) -> Option<KnownParameters> {
        None
    }

    fn parameter_info(&self, _name: &str) -> ParameterInfo {
        ParameterInfo::default()
    }

    fn check(&self, parameters: &[(String, f64)]) -> Result<(), ModelConfigError> {
        for (n, _) in parameters {
            if n.is_empty() || n.chars().any(char::is_whitespace) {
                return Err(ModelConfigError::Field {
                    section: "parameters".into(),
                    key: "include".into(),
                    message: format!("a command model's parameter names have no spaces, got {n:?}"),
                });
            }
        }
        Ok(())
    }

    fn build(&self, parameters: &[(String, f64)], ctx: &BuildContext) -> Result<Box<dyn Model>, ModelConfigError> {
        let (root, temporary) = match &ctx.results_dir {
            Some(d) => (d.join("work"), false),
            None => (std::env::temp_dir().join(format!("paquad-command-{}", std::process::id())), true),
        };
        Ok(Box::new(CommandModel {
            setup: self.clone(),
            parameters: parameters.iter().map(|(n, _)| n.clone()).collect(),
            root,
            temporary,
        }))
    }

    fn describe(&self) -> Vec<(String, String)> {
        let fmt = |f: FileFormat| if f == FileFormat::Json { "json" } else { "text" };
        vec![
            ("command".into(), format!("{:?}", self.command)),
            ("parameters file".into(), format!("{} ({})", self.parameters_file, fmt(self.parameters_format))),
            ("results file".into(), format!("{} ({})", self.results_file, fmt(self.results_format))),
            ("timeout".into(), self.timeout.map(|t| format!("{t} s")).unwrap_or_else(|| "none".into())),
            ("keep_workdirs".into(), self.keep_workdirs.to_string()),
        ]
    }
}

/// The environment variable of parameter `name`: `PAQUAD_PARAM_` and the name in capitals,
/// characters other than ASCII letters and digits as `_`.
pub fn env_name(name: &str) -> String {
    let n: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect();
    format!("PAQUAD_PARAM_{n}")
}

/// The parameters file's text.
pub fn parameters_text(format: FileFormat, names: &[String], x: &[f64]) -> String {
    match format {
        FileFormat::Json => {
            let map: serde_json::Map<String, serde_json::Value> =
                names.iter().zip(x).map(|(n, v)| (n.clone(), serde_json::json!(v))).collect();
            let mut s = serde_json::to_string_pretty(&serde_json::Value::Object(map)).expect("finite numbers");
            s.push('\n');
            s
        }
        FileFormat::Text => names.iter().zip(x).map(|(n, v)| format!("{n} {v:?}\n")).collect(),
    }
}

/// The responses `names` read from a results file's text.
pub fn parse_results(format: FileFormat, text: &str, names: &[String]) -> Result<Vec<f64>, String> {
    let mut found: Vec<Option<f64>> = vec![None; names.len()];
    match format {
        FileFormat::Json => {
            let v: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
            let obj = v.as_object().ok_or("not a JSON object {\"name\": value}")?;
            for (i, n) in names.iter().enumerate() {
                if let Some(val) = obj.get(n) {
                    found[i] = Some(val.as_f64().ok_or_else(|| format!("response {n} is not a number: {val}"))?);
                }
            }
        }
        FileFormat::Text => {
            for (ln, line) in text.lines().enumerate() {
                let line = line.split('#').next().unwrap_or("").trim();
                if line.is_empty() {
                    continue;
                }
                let parts: Vec<&str> = line.split_whitespace().collect();
                let (name, value) = match parts.as_slice() {
                    [a, b] => match (a.parse::<f64>(), b.parse::<f64>()) {
                        (_, Ok(v)) => (*a, v),
                        (Ok(v), Err(_)) => (*b, v),
                        _ => return Err(format!("line {}: expected `name value`, got {line:?}", ln + 1)),
                    },
                    _ => return Err(format!("line {}: expected `name value`, got {line:?}", ln + 1)),
                };
                if let Some(i) = names.iter().position(|n| n == name) {
                    found[i] = Some(value);
                }
            }
        }
    }
    names.iter().zip(found).map(|(n, v)| v.ok_or_else(|| format!("no response {n}"))).collect()
}

/// The command model (see the module docs).
#[derive(Debug)]
pub struct CommandModel {
    setup: CommandSetup,
    parameters: Vec<String>,
    root: PathBuf,
    /// The root is a temporary directory (a plan).
    temporary: bool,
}

impl Drop for CommandModel {
    /// The working directories' root goes when nothing is left in it (every sample succeeded
    /// and none was kept).
    fn drop(&mut self) {
        let _ = std::fs::remove_dir(&self.root);
    }
}

/// The last `n` non-empty lines of a file, joined by " | " (empty if unreadable).
fn tail_lines(path: &Path, n: usize) -> String {
    let mut s = String::new();
    if let Ok(mut f) = std::fs::File::open(path) {
        let _ = f.read_to_string(&mut s);
    }
    let lines: Vec<&str> = s.lines().map(str::trim_end).filter(|l| !l.is_empty()).collect();
    lines[lines.len().saturating_sub(n)..].join(" | ")
}

impl CommandModel {
    fn fail(&self, wd: &Path, what: String) -> EvalError {
        let stderr = tail_lines(&wd.join("stderr.txt"), 5);
        let stderr = if stderr.is_empty() { String::new() } else { format!("; stderr: {stderr}") };
        EvalError::Model(format!("{what} (working directory kept: {}){stderr}", wd.display()))
    }

    fn run(&self, wd: &Path, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        let s = &self.setup;
        if interrupted() {
            return Err(EvalError::Model("interrupted before the command started".into()));
        }
        let here = |e: std::io::Error, what: &str| EvalError::Model(format!("{what} {}: {e}", wd.display()));
        if wd.exists() {
            std::fs::remove_dir_all(wd).map_err(|e| here(e, "cannot clear"))?;
        }
        std::fs::create_dir_all(wd).map_err(|e| here(e, "cannot create"))?;
        std::fs::write(wd.join(&s.parameters_file), parameters_text(s.parameters_format, &self.parameters, x))
            .map_err(|e| here(e, "cannot write the parameters file in"))?;
        let stdout = std::fs::File::create(wd.join("stdout.txt")).map_err(|e| here(e, "cannot write in"))?;
        let stderr = std::fs::File::create(wd.join("stderr.txt")).map_err(|e| here(e, "cannot write in"))?;
        let mut cmd = Command::new(&s.command[0]);
        cmd.args(&s.command[1..])
            .current_dir(wd)
            .stdin(Stdio::null())
            .stdout(stdout)
            .stderr(stderr)
            .env("PAQUAD_PARAMETERS_FILE", &s.parameters_file)
            .env("PAQUAD_RESULTS_FILE", &s.results_file)
            .env("PAQUAD_STUDY_DIR", &s.study_dir)
            .env("PAQUAD_RESPONSES", s.responses.join(" "))
            .process_group(0);
        for (n, v) in self.parameters.iter().zip(x) {
            cmd.env(env_name(n), format!("{v:?}"));
        }
        let mut child = cmd.spawn().map_err(|e| self.fail(wd, format!("cannot start {:?}: {e}", s.command[0])))?;
        let pgid = child.id() as i32;
        let t0 = Instant::now();
        let limit = s.timeout.unwrap_or(f64::INFINITY);
        let mut pause = Duration::from_micros(200);
        let status = loop {
            match child.try_wait() {
                Ok(Some(st)) => break st,
                Ok(None) => {}
                Err(e) => return Err(self.fail(wd, format!("cannot wait for the command: {e}"))),
            }
            let (timed_out, stop) = (t0.elapsed().as_secs_f64() >= limit, interrupted());
            if timed_out || stop {
                // The child is not reaped yet, so its pid (the group id) is still ours.
                // SAFETY: kill(2) on our child's process group; no memory is involved.
                unsafe {
                    libc::kill(-pgid, libc::SIGKILL);
                }
                let _ = child.wait();
                let why = if stop {
                    format!("interrupted (process group {pgid} killed)")
                } else {
                    format!("timed out after {limit} s (process group {pgid} killed)")
                };
                return Err(self.fail(wd, why));
            }
            std::thread::sleep(pause);
            pause = (pause * 2).min(Duration::from_millis(20));
        };
        if !status.success() {
            let how = match (status.code(), std::os::unix::process::ExitStatusExt::signal(&status)) {
                (Some(c), _) => format!("exited with status {c}"),
                (None, Some(sig)) => format!("killed by signal {sig}"),
                _ => format!("failed ({status})"),
            };
            return Err(self.fail(wd, format!("command {how}")));
        }
        let rp = wd.join(&s.results_file);
        let text = std::fs::read_to_string(&rp).map_err(|e| {
            self.fail(wd, format!("command exited with status 0 but results file {}: {e}", s.results_file))
        })?;
        let y = parse_results(s.results_format, &text, &s.responses)
            .map_err(|e| self.fail(wd, format!("results file {}: {e}", s.results_file)))?;
        check_finite(&s.responses, y).map_err(|e| self.fail(wd, format!("results file {}: {e}", s.results_file)))
    }
}

impl Model for CommandModel {
    fn response_names(&self) -> Vec<String> {
        self.setup.responses.clone()
    }

    fn evaluate(&self, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.evaluate_sample(usize::MAX - n, x)
    }

    fn evaluate_sample(&self, index: usize, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        if x.len() != self.parameters.len() {
            return Err(EvalError::Dimension { expected: self.parameters.len(), got: x.len() });
        }
        let name =
            if index > usize::MAX / 2 { format!("call-{}", usize::MAX - index) } else { format!("sample-{index}") };
        let wd = self.root.join(name);
        let r = self.run(&wd, x);
        if r.is_ok() && !self.setup.keep_workdirs {
            let _ = std::fs::remove_dir_all(&wd);
            if self.temporary {
                let _ = std::fs::remove_dir(&self.root);
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn file_formats() {
        let n = names(&["a", "b_2"]);
        let j = parameters_text(FileFormat::Json, &n, &[0.1, -3.0]);
        let v: serde_json::Value = serde_json::from_str(&j).unwrap();
        assert_eq!(v["a"], 0.1);
        assert_eq!(v["b_2"], -3.0);
        assert_eq!(parameters_text(FileFormat::Text, &n, &[0.1, -3.0]), "a 0.1\nb_2 -3.0\n");
        assert_eq!(parse_results(FileFormat::Json, "{\"b_2\": 2, \"a\": 1.5, \"x\": 0}", &n).unwrap(), vec![1.5, 2.0]);
        assert_eq!(parse_results(FileFormat::Text, "# c\na 1.5\n2e0 b_2\n", &n).unwrap(), vec![1.5, 2.0]);
        assert!(parse_results(FileFormat::Text, "a 1.5\n", &n).unwrap_err().contains("no response b_2"));
        assert!(parse_results(FileFormat::Text, "a b c\n", &n).is_err());
        assert!(parse_results(FileFormat::Json, "{\"a\": \"x\", \"b_2\": 1}", &n).is_err());
        assert!(parse_results(FileFormat::Json, "garbage", &n).is_err());
        assert_eq!(env_name("d_sc.1"), "PAQUAD_PARAM_D_SC_1");
    }
}
