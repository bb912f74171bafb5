"""OpenCV object detector: segments the tool and publishes its 4x4 feature matrix (the paper's Object Detector)."""
