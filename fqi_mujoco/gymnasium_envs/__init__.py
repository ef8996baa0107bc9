"""The tasks as Gymnasium environments: the wrapper (`wrapper.DmControlEnv`) and the ids
(`ids`), registered when Gymnasium is imported after `import fqi_mujoco`."""
