within PDO.Examples;
model FinitePulse "Closed loop beyond the paper: finite pulse width, damping per mode, comparator offset"
  parameter Real f1(unit = "1") = 0.19 "Sample ratio of mode 1";
  parameter Real gamma1(unit = "1") = 0.005 "Damping of mode 1";
  parameter Real gamma2(unit = "1") = 0.02 "Damping of mode 2";
  parameter Real delta(unit = "1") = 0.3 "Pulse width as a fraction of Ts";
  parameter Real Ts(unit = "1") = PDO.Functions.samplingPeriod(f1, gamma1) "Sampling period";
  PDO.ModalBeam beam(M = 2, gamma = {gamma1, gamma2}, xi_s = 1, xi_a = 1, Ts = Ts,
    x0 = {0, 0}, pulse_duration = delta*Ts) "Two-mode cantilever, rectangular pulses";
  PDO.PulseController controller(Ts = Ts, L = 0, sigma = 1, F0 = 1e-3, b_pre = 0,
    offset = 1e-4) "Quantiser with an offset, loop sign +1";
equation
  connect(beam.y, controller.y);
  connect(controller.impulse, beam.impulse);
  annotation (
    experiment(StopTime = 135.81346142988746, Interval = 0.33953365357471865),
    Documentation(info="<html>
<p>The loop of <a href=\"modelica://PDO.Examples.PaperFig4\">PaperFig4</a> with the extensions
beyond the paper (docs/model.md &sect;10): every pulse a rectangular force F<sub>0</sub>/(&delta;Ts) for &delta;Ts
(&delta; = 0.3, the same impulse F<sub>0</sub>), mode 2 damped four times as much as mode 1
(&gamma;<sub>2</sub> = 0.02), and a comparator offset y<sub>0</sub> = 10<sup>&minus;4</sup>
(b<sub>n</sub> = sgn(y &minus; y<sub>0</sub>)). The map of pdo-fmu with
PDOParams(gamma=(0.005, 0.02), f1=0.19, pulse_width=0.3, offset=1e-4, x0=(0, 0)) gives
the same pulses. StopTime = 400 Ts.</p>
</html>"));
end FinitePulse;
