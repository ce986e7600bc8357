within PDO;
model PulseController "1-bit quantiser and delay line of the Pulsed Digital Oscillator"
  parameter Real Ts(min = 0) = 0.33953365357471865 "Sampling period (dimensionless time)";
  parameter Integer L(min = 0) = 0 "Extra loop delay in samples (L+1 in total)";
  parameter Integer sigma = 1 "Loop sign of eq. (8), -1 or +1";
  parameter Real F0(min = 0) = 1e-3 "Pulse strength F0 of eq. (8)";
  parameter Integer b_pre = 0 "Bits before the start: -1, 0 (no pulse) or 1";
  Interfaces.RealInput y "Sensed deflection, sampled at every sampling instant";
  Interfaces.RealOutput impulse(start = 0, fixed = true)
    "Impulse J_n = -sigma*F0*b_(n-L-1) of the last sampling instant (J_0 = 0)";
  Interfaces.IntegerOutput b(start = 1, fixed = true)
    "Bit sgn(y) of the last sampling instant (+1 for y >= 0): the bitstream";
protected
  discrete Integer d[L + 1](start = fill(b_pre, L + 1), each fixed = true)
    "Delay line, newest bit first: b_(n-1) ... b_(n-L-1)";
equation
  when sample(0, Ts) then
    b = if y >= 0 then 1 else -1;
    impulse = if time < 0.5*Ts then 0.0 else -sigma*F0*pre(d[L + 1]);
    d = cat(1, {b}, pre(d[1:L]));
  end when;
  annotation (Documentation(info="<html>
<p>At every sampling instant &tau;<sub>n</sub> = nTs the controller samples
b<sub>n</sub> = sgn(y) with sgn(0) = +1 (eq. (10)) and outputs the impulse of
eq. (8), J<sub>n</sub> = &minus;&sigma;F<sub>0</sub>b<sub>n&minus;L&minus;1</sub>: L+1
samples of loop delay (Fig. 1). J<sub>0</sub> = 0 (the initial state of the beam is the
state after the pulse at &tau;<sub>0</sub>); the bits before the start,
b<sub>&minus;L</sub> &hellip; b<sub>&minus;1</sub>, are <code>b_pre</code>. Connect
<code>impulse</code> to <a href=\"modelica://PDO.ModalBeam\">ModalBeam</a>.impulse and
<code>y</code> to ModalBeam.y.</p>
<p>Difference to the FMU PulseController: here <code>impulse</code> and <code>b</code>
are discrete and hold their value between instants (the beam uses the impulse only at
the instants); the FMU outputs 0 between instants and b = sgn(y) of the current input.</p>
<p>Loop sign: with this form of eq. (8) the paper's oscillations (Figs. 4&ndash;5) need
&sigma; = +1: mode i gains energy iff &sigma;&psi;<sub>i</sub>(&xi;<sub>a</sub>)&psi;<sub>i</sub>(&xi;<sub>s</sub>)
sin(2&pi;f<sub>i</sub>(L+1)) &gt; 0 (pdo-fmu README, &quot;Loop sign&quot;).</p>
<p>Tool notes (rumoca 0.10.2): the delay line is written as one array equation
<code>d = cat(1, {b}, pre(d[1:L]))</code>, since element-wise equations on discrete
arrays inside <code>when</code> do not compile there; the instants are
<code>sample(0, Ts)</code>. Both are standard Modelica.</p>
</html>"));
end PulseController;
