"""Live view of the running graph in Foxglove through the Foxglove SDK's WebSocket server."""
