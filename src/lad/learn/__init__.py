"""Learning assistance (thesis §§4.2.3, 5.3): GLAD, the chapter-4 baselines, tuning, ONNX export and the
learned assistant. The only layer that imports jax, optax, torch, scikit-learn, optuna, onnx and onnxruntime."""
