//! Watching one peer process for its end without listing every node of the system.
//!
//! iceoryx2 tells whether a node lives by listing all nodes and reading each one's state
//! (`Node::state_of`): a cost that grows with the number of processes. A world that asks it
//! for each of 500 blocks, or 500 agents that ask it for their world, spend the cores on it.
//! A [`PeerWatch`] is taken once, when the peer is known (its hello, the run information),
//! from the publisher's node id, which carries the process id: a Linux process file
//! descriptor (`pidfd`) that becomes readable when the process ends, whatever its parent
//! does with it (a killed, not yet reaped process already reads as ended). Asking costs one
//! `poll` with no wait.

use crate::{publisher_alive, Ipc};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;
use std::fmt::Debug;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

/// The end of one publisher's process, watched through a process file descriptor, or (where
/// the kernel has none) through iceoryx2's node listing.
#[derive(Debug)]
pub struct PeerWatch {
    pidfd: Option<OwnedFd>,
}

impl PeerWatch {
    /// Watches the process of the (first) publisher of `service`, when there is one whose
    /// node is alive now. `None`: there is no live publisher.
    pub fn of_publisher<P, H>(
        node: &Node<Ipc>,
        service: &publish_subscribe::PortFactory<Ipc, P, H>,
    ) -> Option<Self>
    where
        P: IceoryxSend + Debug + ?Sized,
        H: Debug + ZeroCopySend,
    {
        let mut pid = None;
        service.dynamic_config().list_publishers(|details| {
            if let Ok(p) = details.node_id.pid::<Ipc>() {
                pid = Some(p.value());
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        let pid = pid?;
        let pidfd = open_pidfd(pid);
        // The descriptor refers to whatever process has this id now: it is the publisher's
        // only if the publisher is still alive after it was taken.
        if !publisher_alive(node, service) {
            return None;
        }
        Some(Self { pidfd })
    }

    /// Watches the publisher of `service` as [`PeerWatch::of_publisher`] does; when there is
    /// no live publisher now, each [`PeerWatch::alive`] asks iceoryx2 (and so says no).
    pub fn of_publisher_or_ask<P, H>(
        node: &Node<Ipc>,
        service: &publish_subscribe::PortFactory<Ipc, P, H>,
    ) -> Self
    where
        P: IceoryxSend + Debug + ?Sized,
        H: Debug + ZeroCopySend,
    {
        Self::of_publisher(node, service).unwrap_or(Self { pidfd: None })
    }

    /// Whether the watched process still runs. Without a process descriptor (a kernel
    /// before 5.3) this asks iceoryx2, whose answer costs a listing of all nodes.
    pub fn alive<P, H>(
        &self,
        node: &Node<Ipc>,
        service: &publish_subscribe::PortFactory<Ipc, P, H>,
    ) -> bool
    where
        P: IceoryxSend + Debug + ?Sized,
        H: Debug + ZeroCopySend,
    {
        match &self.pidfd {
            Some(fd) => !ended(fd),
            None => publisher_alive(node, service),
        }
    }
}

fn open_pidfd(pid: i32) -> Option<OwnedFd> {
    // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid, 0) };
    if fd < 0 {
        return None;
    }
    // SAFETY: the descriptor was just returned by the kernel and is owned by nobody else.
    Some(unsafe { OwnedFd::from_raw_fd(fd as i32) })
}

/// Whether the process behind `fd` has ended: the descriptor reads ready then.
fn ended(fd: &OwnedFd) -> bool {
    let mut p = libc::pollfd {
        fd: fd.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd, no wait.
    let n = unsafe { libc::poll(&mut p, 1, 0) };
    n > 0 && p.revents & (libc::POLLIN | libc::POLLHUP | libc::POLLERR) != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_reads_alive_until_it_ends_then_ended_before_it_is_reaped() {
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let fd = open_pidfd(child.id() as i32).expect("pidfd_open on Linux");
        assert!(!ended(&fd));
        // SAFETY: signalling our own child.
        unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
        let t = std::time::Instant::now();
        while !ended(&fd) && t.elapsed() < std::time::Duration::from_secs(10) {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        // Not reaped yet: a zombie already reads as ended.
        assert!(ended(&fd));
        child.wait().unwrap();
    }
}
