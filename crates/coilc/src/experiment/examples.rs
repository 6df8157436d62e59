//! The experiments shipped with coilc (`coilc example`): each a TOML file
//! (and any data files it needs) embedded in the library, so that the
//! default run and the examples are read by the same loader as a user's
//! file.

/// A shipped experiment.
#[derive(Debug, Clone, Copy)]
pub struct Example {
    /// Its name (`coilc example NAME`).
    pub name: &'static str,
    /// One line on what it shows.
    pub summary: &'static str,
    /// The experiment file, TOML.
    pub toml: &'static str,
    /// Data files it refers to, `(file name, contents)`, written next to it.
    pub files: &'static [(&'static str, &'static str)],
}

const EXAMPLES: &[Example] = &[
    Example {
        name: "paper",
        summary: "the PUMA 560 experiment of the paper (the default run): comparison, transient growth, eps study",
        toml: include_str!("../../experiments/paper.toml"),
        files: &[],
    },
    Example {
        name: "paper-pd",
        summary: "the paper experiment with a PD-type learning law (one comparison part)",
        toml: include_str!("../../experiments/paper-pd.toml"),
        files: &[],
    },
    Example {
        name: "planar-2link",
        summary: "a two-link arm written as a DH table in the file, an unmodelled tip payload, the elbow near its limit",
        toml: include_str!("../../experiments/planar-2link.toml"),
        files: &[],
    },
    Example {
        name: "csv-trajectory",
        summary: "the two-link arm tracking a trajectory read from a CSV file shipped next to it",
        toml: include_str!("../../experiments/csv-trajectory.toml"),
        files: &[(
            "csv-trajectory.csv",
            include_str!("../../experiments/csv-trajectory.csv"),
        )],
    },
    Example {
        name: "ur5-table",
        summary: "a UR5 (URDF) with an unmodelled 4 kg part whose tool dips towards a table top it must stay above (a workspace constraint)",
        toml: include_str!("../../experiments/ur5-table.toml"),
        files: &[("ur5.urdf", include_str!("../../experiments/ur5.urdf"))],
    },
    Example {
        name: "epsilon-sweep",
        summary: "a sweep (`coilc sweep`): BEA on the paper experiment for delta 0.005 ... 0.035 rad (paper Fig. 3)",
        toml: include_str!("../../experiments/epsilon-sweep.toml"),
        files: &[],
    },
    Example {
        name: "robustness",
        summary: "a sweep (`coilc sweep`): 200 random payloads, tools, feedback gains and trajectories near the limits",
        toml: include_str!("../../experiments/robustness.toml"),
        files: &[],
    },
];

/// Every shipped experiment, the default (`paper`) first.
pub fn examples() -> &'static [Example] {
    EXAMPLES
}

impl Example {
    /// Writes the experiment file (`NAME.toml`) and its data files into
    /// `dir` (created if missing), each atomically
    /// ([`crate::persist::write_atomic`]); returns the paths written, the
    /// experiment file first. The file names its data files relative to
    /// itself, so it loads from there.
    pub fn write_to(&self, dir: &std::path::Path) -> std::io::Result<Vec<std::path::PathBuf>> {
        std::fs::create_dir_all(dir)?;
        let mut written = Vec::with_capacity(1 + self.files.len());
        let path = dir.join(format!("{}.toml", self.name));
        crate::persist::write_atomic(&path, self.toml.as_bytes())?;
        written.push(path);
        for (file, text) in self.files {
            let p = dir.join(file);
            crate::persist::write_atomic(&p, text.as_bytes())?;
            written.push(p);
        }
        Ok(written)
    }
}

/// The shipped experiment called `name`.
pub fn example(name: &str) -> Option<&'static Example> {
    EXAMPLES.iter().find(|e| e.name == name)
}
