# Writes the hand-made IR used by the emitter's unit tests, its references in closed form.
import json, math
q = [0.3, -0.7, 1.1]; qd = [0.4, -1.3, 0.2]; base = [0.1 * (k + 1) - 0.55 for k in range(15)]
m, l = 1.5, 0.6
a, b, c = q
J = [[m * l * l, m * l * math.cos(b), 0.0],
     [m * l * math.cos(b), 0.5 * m, 0.0],
     [0.0, 0.0, 2 * m]]
f0 = m * l * math.sin(b) * qd[0] ** 2
f = [f0, -f0, base[0] * m + math.cos(b) * m]
K = 0.5 * m * (qd[0] ** 2 + qd[1] ** 2)
U = (1 / l) * (math.sqrt(abs(c)) / l - abs(c) ** 0.5)
inputs = [{"name": "q", "shape": [3]}, {"name": "qd", "shape": [3]},
          {"name": "base", "shape": [15]}, {"name": "params", "shape": [2]}]
ref_in = {"q": q, "qd": qd, "base": base, "params": [m, l]}
mb = {
  "name": "mass_matrix_and_bias", "inputs": inputs,
  "outputs": [
    {"name": "J", "shape": [3, 3], "symmetric": True,
     "nonzeros": [[0, 0], [0, 1], [1, 1], [2, 2]], "values": [6, 8, 10, 11]},
    {"name": "f", "shape": [3], "symmetric": False,
     "nonzeros": [[0], [1], [2]], "values": [15, 16, 23]}],
  "ops": [["input", 3, 0], ["input", 3, 1], ["input", 0, 1], ["sin", 2], ["cos", 2],
          ["sq", 1], ["mul", 0, 5], ["mul", 0, 1], ["mul", 7, 4], ["const", 0.5],
          ["mul", 9, 0], ["twice", 0], ["input", 1, 0], ["mul", 7, 3], ["sq", 12],
          ["mul", 13, 14], ["neg", 15], ["tan", 2], ["input", 2, 0], ["mul", 18, 0],
          ["input", 0, 1], ["cos", 20], ["mul", 21, 0], ["add", 19, 22]],
  "casadi_op_count": 16,
  "reference": [{"inputs": ref_in, "outputs": {"J": J, "f": f}}],
}
en = {
  "name": "energies", "inputs": inputs,
  "outputs": [
    {"name": "K", "shape": [], "symmetric": False, "nonzeros": [[]], "values": [8]},
    {"name": "U", "shape": [], "symmetric": False, "nonzeros": [[]], "values": [17]}],
  "ops": [["input", 3, 0], ["input", 1, 0], ["input", 1, 1], ["sq", 1], ["sq", 2],
          ["add", 3, 4], ["mul", 0, 5], ["const", 0.5], ["mul", 7, 6], ["input", 0, 2],
          ["abs", 9], ["sqrt", 10], ["input", 3, 1], ["inv", 12], ["div", 11, 12],
          ["pow", 10, 7], ["sub", 14, 15], ["mul", 13, 16]],
  "casadi_op_count": 13,
  "reference": [{"inputs": ref_in, "outputs": {"K": K, "U": U}}],
}
ir = {"schema": "eomgen-ir/1", "model": "tiny", "module": "tiny", "mode": "parametric",
      "strategy": "lagrange", "model_file": "models/tiny.toml", "model_sha256": "ab" * 32,
      "generator": {"deriver": "hand", "casadi": "none"}, "coordinates": ["a", "b", "c"],
      "base_inputs": ["delta", "psi", "gamma", "delta_dot", "psi_dot", "gamma_dot",
                      "delta_ddot", "psi_ddot", "gamma_ddot", "v_a_x", "v_a_y", "v_a_z",
                      "a_a_x", "a_a_y", "a_a_z"],
      "parameters": [{"name": "m", "default": 1.5}, {"name": "l", "default": 0.6}],
      "functions": [mb, en]}
print(json.dumps(ir, indent=1))
