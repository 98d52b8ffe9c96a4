"""The numpy core: frames, bias lock, Kalman filter, observer, contact, forces, events, pipeline."""
