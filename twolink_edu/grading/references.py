"""The package's own implementation of what each graded question asks for (``module:qualname``).

A question's answer may not be taken from these: an answer that imports one of them, or calls it
while it is being graded, scores 0 for that question (``twolink-edu grade`` says why).  The
book must not print them either (a test keeps it so).
"""

REFERENCES: dict[str, dict[str, list[str]]] = {
    "01_two_link_arm": {
        "q1": ["twolink_edu.kinematics:dh_transform"],
        "q2": ["twolink_edu.kinematics:forward_kinematics", "twolink_edu.kinematics:dh_chain"],
        "q3": ["twolink_edu.kinematics:inverse_kinematics"],
        "q4": ["twolink_edu.kinematics:workspace"],
    },
    "02_reaching_mdp": {
        "q1": ["twolink_edu.task:ReachTask.reward"],
        "q2": ["twolink_edu.task:ReachTask.is_inside"],
        "q3": ["twolink_edu.task:ReachTask.reward", "twolink_edu.task:ReachTask.outcome"],
        "q4": ["twolink_edu.task:ReachTask.outcome"],
    },
    "03_physical_arm": {
        "q1": ["twolink_edu.envs.physics:PhysicsArms.move"],
        "q2": ["twolink_edu.kinematics:joint_angles"],
        "q3": ["twolink_edu.dynamics:gravity_torque"],
    },
    "04_neural_networks": {
        "q1": ["twolink_edu.nn:Linear.backward"],
        "q2": ["twolink_edu.nn:Tanh.backward"],
        "q3": ["twolink_edu.nn:LayerNorm.forward"],
        "q4": ["twolink_edu.nn:LayerNorm.backward"],
        "q5": ["twolink_edu.optim:Adam._update", "twolink_edu.optim:Optimizer.step"],
    },
    "05_ddpg": {
        "q1": ["twolink_edu.algos.ddpg:DDPG.bellman_target"],
        "q2": ["twolink_edu.nn:soft_update"],
        "q3": ["twolink_edu.algos.ddpg:DDPG.critic_gradient"],
        "q4": ["twolink_edu.algos.ddpg:DDPG.actor_gradient"],
        "q5": ["twolink_edu.noise:GaussianNoise.decay_step"],
        "q6": ["twolink_edu.policies:DeterministicActor.forward"],
    },
    "06_a3c": {
        "q1": ["twolink_edu.algos.onpolicy:n_step_returns"],
        "q2": ["twolink_edu.policies:gaussian_log_prob"],
        "q3": ["twolink_edu.policies:gaussian_entropy"],
        "q4": ["twolink_edu.policies:gaussian_log_prob_grad"],
    },
    "07_ppo_dppo": {
        "q1": ["twolink_edu.algos.ppo:clipped_surrogate"],
        "q2": ["twolink_edu.algos.ppo:clipped_surrogate"],
        "q3": ["twolink_edu.algos.onpolicy:gae"],
        "q4": ["twolink_edu.algos.ppo:Learner.update"],
    },
    "08_comparison": {
        "q1": ["twolink_edu.algos.common:History.moving_mean"],
        "q2": ["twolink_edu.curves:episodes_to_success"],
        "q3": ["twolink_edu.curves:bootstrap_ci"],
    },
    "09_parameter_noise": {
        "q1": ["twolink_edu.noise:policy_distance"],
        "q2": ["twolink_edu.noise:AdaptiveParamNoise.adapt"],
        "q3": ["twolink_edu.noise:AdaptiveParamNoise.perturb"],
    },
    "11_three_dimensions": {
        "q1": ["twolink_edu.kinematics3d:forward_kinematics_3d"],
        "q2": ["twolink_edu.kinematics3d:inverse_kinematics_3d"],
        "q3": ["twolink_edu.kinematics3d:jacobian_3d"],
        "q4": ["twolink_edu.dynamics3d:mass_matrix_3d"],
    },
}


def of(exercise: str, question: str) -> list[str]:
    """The references of one question (none if the exercise or question is not listed)."""
    return REFERENCES.get(exercise, {}).get(question, [])


def all_of(exercise: str) -> list[str]:
    """Every reference of an exercise, each once."""
    return sorted({ref for refs in REFERENCES.get(exercise, {}).values() for ref in refs})
