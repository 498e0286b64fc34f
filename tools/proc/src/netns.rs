//! Two machines on one: a pair of network namespaces joined by a veth pair, with private
//! addresses of their own (a /30 in 10.213.0.0/16: traffic stays inside the two
//! namespaces), for the tests and `swarm bench --netns` that run a world in one and its
//! agents in the other. Making a pair needs root (and `ip` from iproute2); a [`Pair`] deletes
//! both namespaces (and so the veth pair) when dropped, on every exit path that unwinds, and
//! [`Pair::make`] first deletes the pairs of processes that died without dropping theirs.

use std::path::Path;
use std::process::Command;

/// Namespace names start with this, then `w` (the world's) or `a` (the agents'), the
/// caller's tag and the pid of the process that made them.
const PREFIX: &str = "swlp";
/// Where `ip netns` keeps its namespaces.
const RUN_NETNS: &str = "/run/netns";

/// The two namespaces and their veth pair.
#[derive(Debug)]
pub struct Pair {
    /// The world's namespace.
    pub world: String,
    /// The agents' namespace.
    pub agents: String,
    /// The world's address on the veth pair (the agents' is the next one).
    pub world_ip: String,
    /// The agents' end of the veth pair (inside [`Pair::agents`]).
    pub agents_dev: String,
}

/// Runs `ip ARGS`; its error output when it fails.
pub fn ip(args: &[&str]) -> Result<(), String> {
    run("ip", args)
}

/// Runs `tc ARGS`; its error output when it fails.
pub fn tc(args: &[&str]) -> Result<(), String> {
    run("tc", args)
}

fn run(program: &str, args: &[&str]) -> Result<(), String> {
    let out = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| format!("{program} {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{program} {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl Pair {
    /// Makes the pair (`tag`: a few letters telling the caller's pairs apart), or says why it
    /// cannot be made here (not root, no `ip`, no namespaces).
    pub fn make(tag: &str) -> Result<Pair, String> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("not root".into());
        }
        sweep_stale();
        let id = std::process::id();
        let sub = (id % 200) as u8 + 20;
        // Constructed first, so that a failure half-way is cleaned up by its drop.
        let pair = Pair {
            world: format!("{PREFIX}w{tag}{id}"),
            agents: format!("{PREFIX}a{tag}{id}"),
            world_ip: format!("10.213.{sub}.1"),
            agents_dev: format!("va{tag}{id}"),
        };
        let vw = format!("vw{tag}{id}");
        let va = &pair.agents_dev;
        ip(&["netns", "add", &pair.world])?;
        ip(&["netns", "add", &pair.agents])?;
        ip(&["link", "add", &vw, "type", "veth", "peer", "name", va])?;
        ip(&["link", "set", &vw, "netns", &pair.world])?;
        ip(&["link", "set", va, "netns", &pair.agents])?;
        let agent_ip = format!("10.213.{sub}.2/30");
        let world_cidr = format!("{}/30", pair.world_ip);
        ip(&["-n", &pair.world, "addr", "add", &world_cidr, "dev", &vw])?;
        ip(&["-n", &pair.agents, "addr", "add", &agent_ip, "dev", va])?;
        for (ns, dev) in [(&pair.world, &vw), (&pair.agents, va)] {
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(pair)
    }

    /// `program` in namespace `ns`, run from `dir` (`ip netns exec` runs it in place: the
    /// process is it).
    pub fn exec(ns: &str, program: &Path, dir: &Path) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns]).arg(program).current_dir(dir);
        c
    }

    /// `program` in the world's namespace.
    pub fn in_world(&self, program: &Path, dir: &Path) -> Command {
        Pair::exec(&self.world, program, dir)
    }

    /// `program` in the agents' namespace.
    pub fn in_agents(&self, program: &Path, dir: &Path) -> Command {
        Pair::exec(&self.agents, program, dir)
    }

    /// `tcp/WORLD_IP:PORT`: an endpoint of the world's end of the pair.
    pub fn world_endpoint(&self, port: u16) -> String {
        format!("tcp/{}:{port}", self.world_ip)
    }
}

impl Drop for Pair {
    fn drop(&mut self) {
        // Deleting a namespace deletes the veth end inside it, and so the pair.
        let _ = ip(&["netns", "delete", &self.world]);
        let _ = ip(&["netns", "delete", &self.agents]);
    }
}

/// Deletes the namespaces of pairs whose maker is gone (killed before its drop ran).
fn sweep_stale() {
    let Ok(dir) = std::fs::read_dir(RUN_NETNS) else {
        return;
    };
    for entry in dir.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(pid) = maker(&name) {
            if !crate::procfs::alive(pid) {
                let _ = ip(&["netns", "delete", &name]);
            }
        }
    }
}

/// The pid in a pair's namespace name (`swlpw<tag><pid>`, `swlpa<tag><pid>`).
fn maker(name: &str) -> Option<u32> {
    let rest = name
        .strip_prefix(PREFIX)?
        .strip_prefix(['w', 'a'])?
        .trim_start_matches(|c: char| c.is_ascii_alphabetic());
    rest.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pairs_namespace_names_its_maker() {
        assert_eq!(maker("swlpwd4242"), Some(4242));
        assert_eq!(maker("swlpab17"), Some(17));
        assert_eq!(maker("swlpx1"), None);
        // Not a name of this module's (an older test's, say): never swept.
        assert_eq!(maker("swlwd4242"), None);
        assert_eq!(maker("other"), None);
        assert_eq!(maker("swlpwd"), None);
    }
}
