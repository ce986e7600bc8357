within PDO.Functions;
function modeShapes "Mode shapes psi_i(xi) of the clamped-free beam, numerically stable form"
  input Real xi(min = 0, max = 1, unit = "1") "Axial position (0 = clamp, 1 = tip)";
  input Integer M(min = 1) "Number of modes";
  output Real psi[M](each unit = "1") "psi_1(xi) ... psi_M(xi), normalised to unit square integral";
protected
  Real Omega[M](each unit = "1") = cantileverRoots(M) "Spatial frequencies";
  Real e1(unit = "1") "exp(-Omega)";
  Real d(unit = "1") "1 - exp(-2 Omega) + 2 exp(-Omega) sin(Omega)";
  Real nu(unit = "1") "Coefficient nu_i of eq. (5)";
  Real kappa(unit = "1") "sin(Omega) - cos(Omega) - exp(-Omega)";
algorithm
  for i in 1:M loop
    e1 := exp(-Omega[i]);
    d := 1 - e1*e1 + 2*e1*sin(Omega[i]);
    nu := (1 + e1*e1 + 2*e1*cos(Omega[i]))/d;
    kappa := sin(Omega[i]) - cos(Omega[i]) - e1;
    psi[i] := exp(-Omega[i]*xi) - cos(Omega[i]*xi) + nu*sin(Omega[i]*xi)
      + kappa*(exp(Omega[i]*(xi - 1)) - exp(-Omega[i]*(xi + 1)))/d;
  end for;
  annotation (Documentation(info="<html>
<p>The shape of eq. (5), &psi;(&xi;) = cosh &Omega;&xi; &minus; cos &Omega;&xi; +
&nu;(sin &Omega;&xi; &minus; sinh &Omega;&xi;), rewritten so that every exponential is
&le; 1 (the printed form loses all digits from mode ~8 on and overflows for
&Omega; &gt; 710):</p>
<p>&psi;(&xi;) = e<sup>&minus;&Omega;&xi;</sup> &minus; cos &Omega;&xi; + &nu; sin &Omega;&xi;
+ &kappa; (e<sup>&Omega;(&xi;&minus;1)</sup> &minus; e<sup>&minus;&Omega;(&xi;+1)</sup>)/D,
with &kappa; = sin &Omega; &minus; cos &Omega; &minus; e<sup>&minus;&Omega;</sup>,
D = 1 &minus; e<sup>&minus;2&Omega;</sup> + 2e<sup>&minus;&Omega;</sup> sin &Omega; and
&nu; = (1 + e<sup>&minus;2&Omega;</sup> + 2e<sup>&minus;&Omega;</sup> cos &Omega;)/D.
Normalisation: &int;<sub>0</sub><sup>1</sup> &psi;<sub>i</sub>&psi;<sub>j</sub> d&xi; =
&delta;<sub>ij</sub>, so &psi;<sub>i</sub>(1) = 2(&minus;1)<sup>i+1</sup>.</p>
</html>"));
end modeShapes;
