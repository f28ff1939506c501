"""The stack's Zenoh router (zenoh-python in router mode): the rendezvous of every service."""
