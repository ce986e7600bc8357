within PDO.Examples;
model OpenLoopBeam "Two-mode beam driven by a given periodic impulse train (no feedback)"
  parameter Real Ts(unit = "1") = 0.33953365357471865 "Sampling period";
  parameter Real pattern[5](each unit = "1") = {1e-3, 1e-3, -1e-3, 0, -1e-3} "Impulses, repeated every 5 samples";
  PDO.ModalBeam beam(M = 2, gamma = {0.005, 0.005}, xi_s = 1, xi_a = 0.8, Ts = Ts, x0 = {0, 0})
    "Two-mode cantilever, at rest, kicked at xi = 0.8";
  discrete Real J(start = 0, fixed = true, unit = "1") "Impulse of the last sampling instant";
  discrete Integer n(start = 0, fixed = true) "Index of the last sampling instant";
equation
  when sample(0, Ts) then
    n = pre(n) + 1;
    J = if time < 0.5*Ts then 0.0 else pattern[mod(pre(n) - 1, 5) + 1];
  end when;
  beam.impulse = J;
  annotation (
    experiment(StopTime = 135.81346142988746, Interval = 0.33953365357471865),
    Documentation(info="<html>
<p>The beam alone, kicked at &tau;<sub>n</sub> = nTs (n &ge; 1) by J<sub>n</sub> =
pattern[(n&minus;1) mod 5 + 1]: a check of the beam's semantics without the quantiser.
StopTime = 400 Ts.</p>
</html>"));
end OpenLoopBeam;
