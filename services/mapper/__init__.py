"""The mapper: OctoMap from depth, a layered 2-D grid (occupancy, raw, thick, cost), frontiers, depth slice."""
