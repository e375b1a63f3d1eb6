"""The paper's experiments: IK precision (Fig. 5) and, later, the controller comparison."""
