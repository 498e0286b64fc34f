//! What a service's ports tell of the processes behind them: whether a publisher's process
//! lives, its process id, and the clean-up of a dead one's port.

use crate::{config, Ipc};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;
use std::fmt::Debug;

/// Whether some publisher of `service` belongs to a node whose process is alive. A process
/// killed without clean-up leaves its publisher registered; its node reads as dead.
pub fn publisher_alive<P, H>(
    node: &Node<Ipc>,
    service: &publish_subscribe::PortFactory<Ipc, P, H>,
) -> bool
where
    P: IceoryxSend + Debug + ?Sized,
    H: Debug + ZeroCopySend,
{
    let mut alive = false;
    service.dynamic_config().list_publishers(|details| {
        if let Ok(Some(NodeState::Alive(_))) = Node::<Ipc>::state_of(node.config(), details.node_id)
        {
            alive = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    });
    alive
}

/// Clears the resources of dead nodes when the only publishers of `service` are dead ones
/// (a killed agent's, which still holds the block a restarted agent claims); whether it
/// did.
pub fn clear_dead_publisher<P, H>(
    node: &Node<Ipc>,
    service: &publish_subscribe::PortFactory<Ipc, P, H>,
) -> bool
where
    P: IceoryxSend + Debug + ?Sized,
    H: Debug + ZeroCopySend,
{
    if publisher_alive(node, service) {
        return false;
    }
    node.try_cleanup_dead_nodes().cleanups > 0
}

/// The pid of a live process with a node named `name` (a world of the same run prefix,
/// say), if there is one. Dead nodes do not count.
pub fn live_node_pid(name: &str) -> Option<i32> {
    use iceoryx2::node::NodeView;
    let Ok(cfg) = config() else {
        return None;
    };
    let mut pid = None;
    let _ = Node::<Ipc>::list(cfg, |state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = view.details() {
                if d.name().as_str() == name {
                    pid = Some(d.process_id().value());
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    });
    pid
}

/// Process ids of the live processes that publish on `service` (the owner of a block, the
/// world, the recorder).
pub fn publisher_pids<P, H>(
    node: &Node<Ipc>,
    service: &publish_subscribe::PortFactory<Ipc, P, H>,
) -> Vec<i32>
where
    P: IceoryxSend + Debug + ?Sized,
    H: Debug + ZeroCopySend,
{
    use iceoryx2::node::NodeView;
    let mut pids = Vec::new();
    service.dynamic_config().list_publishers(|details| {
        if let Ok(Some(NodeState::Alive(view))) =
            Node::<Ipc>::state_of(node.config(), details.node_id)
        {
            if let Some(d) = view.details() {
                pids.push(d.process_id().value());
            }
        }
        CallbackProgression::Continue
    });
    pids.sort_unstable();
    pids.dedup();
    pids
}
