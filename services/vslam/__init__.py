"""VSLAM service: feature-based RGB-D SLAM exporting what the MAM needs (see vslam.tracker)."""
