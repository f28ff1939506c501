"""Vision recognizer: objects found, recognised by colour and shape, and placed in the map; camera calibration."""
