<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="ReflexAnkle"
  instantiationToken="{0124f48e-39ff-4902-4dc8-b72bb74f6ebb}"
  description="Reflex-controlled ankle muscles (tibialis anterior and soleus of both legs, Hill-type, with delayed reflex feedback of muscle length, velocity and force; Verdaasdonk et al.) as an actuator: joint angle and velocity in, muscle moment out"
  version="0.1.0"
  generationTool="reflex-stance 0.1.0"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="ReflexAnkle"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="true"
    providesAdjointDerivatives="false"
    canHandleVariableCommunicationStepSize="true"
    maxOutputDerivativeOrder="2"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    hasEventMode="false"/>

  <UnitDefinitions>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
      <DisplayUnit name="mm" factor="1000.0"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="ms" factor="1000.0"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2" rad="-1"/>
      <DisplayUnit name="N.m/deg" factor="0.017453292519943295"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="1/m">
      <BaseUnit m="-1"/>
    </Unit>
    <Unit name="s/m">
      <BaseUnit m="-1" s="1"/>
    </Unit>
    <Unit name="1/N">
      <BaseUnit kg="-1" m="-1" s="2"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <Float64Type name="s" unit="s"/>
    <Float64Type name="1/m" unit="1/m"/>
    <Float64Type name="s/m" unit="s/m"/>
    <Float64Type name="1/N" unit="1/N"/>
    <Float64Type name="m" unit="m"/>
    <Float64Type name="N" unit="N"/>
    <Float64Type name="1/s" unit="1/s"/>
    <Float64Type name="rad" unit="rad"/>
    <Float64Type name="rad/s" unit="rad/s"/>
    <Float64Type name="N.m" unit="N.m"/>
    <Float64Type name="m shown in mm" unit="m" displayUnit="mm"/>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="State changes of the instance: initialization, parameter changes, steps, the fall"/>
    <Category name="logStatusWarning" description="Calls that returned fmi3Warning"/>
    <Category name="logStatusDiscard" description="Calls that returned fmi3Discard (never: a failed step is an fmi3Error)"/>
    <Category name="logStatusError" description="Calls that returned fmi3Error, with the reason"/>
    <Category name="logStatusFatal" description="Calls that returned fmi3Fatal"/>
    <Category name="logAll" description="All of the above"/>
  </LogCategories>

  <DefaultExperiment startTime="0.0" stopTime="10.0" tolerance="1e-5" stepSize="0.001"/>

  <ModelVariables>
    <Float64 name="time" valueReference="1000000" description="Simulation time" causality="independent" variability="continuous" declaredType="s"/>
    <Float64 name="u" valueReference="0" description="Neural input of both muscles (co-contraction level), 0..1" causality="parameter" variability="tunable" start="0.1"/>
    <Float64 name="kp" valueReference="1" description="Reflex gain on muscle length (stretch reflex)" causality="parameter" variability="tunable" declaredType="1/m" start="50.0"/>
    <Float64 name="kv" valueReference="2" description="Reflex gain on muscle velocity" causality="parameter" variability="tunable" declaredType="s/m" start="10.0"/>
    <Float64 name="kf" valueReference="3" description="Reflex gain on muscle (SE) force, positive = positive feedback" causality="parameter" variability="tunable" declaredType="1/N" start="0.0"/>
    <Float64 name="tau" valueReference="4" description="Reflex time delay; history before the start time is the initial state" causality="parameter" variability="fixed" declaredType="s" start="0.05"/>
    <Float64 name="SC" valueReference="5" description="Steepness of the tanh smoothing of the activation and force-velocity switches (Appendix B)" causality="parameter" variability="fixed" start="1000.0"/>
    <Float64 name="n_legs" valueReference="6" description="Number of legs whose muscle pair acts on the pendulum" causality="parameter" variability="fixed" start="2.0"/>
    <Float64 name="a_min" valueReference="7" description="Floor of activation and excitation that keeps the CE equation finite" causality="parameter" variability="fixed" start="1e-5"/>
    <Float64 name="r" valueReference="8" description="Moment arm of both muscles about the ankle" causality="parameter" variability="fixed" declaredType="m" start="0.04"/>
    <Float64 name="l_m0" valueReference="9" description="Rest length of the muscle (CE plus SE)" causality="parameter" variability="fixed" declaredType="m" start="0.305"/>
    <Float64 name="l_t" valueReference="10" description="Tendon (SE slack) length" causality="parameter" variability="fixed" declaredType="m" start="0.27"/>
    <Float64 name="l_ce0" valueReference="11" description="Optimum CE length, normalised on l_m0" causality="parameter" variability="fixed" start="0.1"/>
    <Float64 name="l_cesh" valueReference="12" description="Width of the CE force-length curve, normalised on l_m0" causality="parameter" variability="fixed" start="0.03"/>
    <Float64 name="F_max" valueReference="13" description="Maximum isometric force of one muscle" causality="parameter" variability="fixed" declaredType="N" start="8792.0"/>
    <Float64 name="mv_er" valueReference="14" description="Scaling of the maximum contraction velocity with activation" causality="parameter" variability="fixed" start="0.5"/>
    <Float64 name="mv_vm" valueReference="15" description="Maximum contraction velocity of the unloaded CE, in l_m0 per second" causality="parameter" variability="fixed" declaredType="1/s" start="2.0"/>
    <Float64 name="mv_sh" valueReference="16" description="Curvature of the force-velocity relation" causality="parameter" variability="fixed" start="0.2"/>
    <Float64 name="mv_shl" valueReference="17" description="Shape of the lengthening part of the force-velocity relation" causality="parameter" variability="fixed" start="0.5"/>
    <Float64 name="mv_ml" valueReference="18" description="Maximum force gain of a lengthening muscle" causality="parameter" variability="fixed" start="1.3"/>
    <Float64 name="se_sh" valueReference="19" description="Curvature of the exponential SE spring" causality="parameter" variability="fixed" start="4.4"/>
    <Float64 name="se_xm" valueReference="20" description="SE extension at F_max, normalised on l_m0" causality="parameter" variability="fixed" start="0.043"/>
    <Float64 name="tau_ac" valueReference="21" description="Activation time constant (rising activation)" causality="parameter" variability="fixed" declaredType="s" start="0.01133"/>
    <Float64 name="tau_da" valueReference="22" description="Deactivation time constant (falling activation)" causality="parameter" variability="fixed" declaredType="s" start="0.03158"/>
    <Float64 name="theta" valueReference="23" description="Ankle angle of the body model, forward positive (the stance model&apos;s convention); continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)" causality="input" variability="continuous" declaredType="rad" start="0.0"/>
    <Float64 name="omega" valueReference="24" description="Angular velocity of the body about the ankle; continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)" causality="input" variability="continuous" declaredType="rad/s" start="0.0"/>
    <Float64 name="du_ta" valueReference="25" description="Neural input fluctuation added to u of the tibialis anterior" causality="input" variability="continuous" start="0.0"/>
    <Float64 name="du_sol" valueReference="26" description="Neural input fluctuation added to u of the soleus" causality="input" variability="continuous" start="0.0"/>
    <Float64 name="M_mus" valueReference="27" description="Net muscle moment of both legs about the ankle, positive tilts forward: apply it to the body" causality="output" variability="continuous" initial="calculated" declaredType="N.m"/>
    <Float64 name="F_ta" valueReference="28" description="SE force of the tibialis anterior of one leg" causality="output" variability="continuous" initial="calculated" declaredType="N"/>
    <Float64 name="F_sol" valueReference="29" description="SE force of the soleus of one leg" causality="output" variability="continuous" initial="calculated" declaredType="N"/>
    <Float64 name="a_ta" valueReference="30" description="Active state of the tibialis anterior" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="a_sol" valueReference="31" description="Active state of the soleus" causality="output" variability="continuous" initial="calculated"/>
    <Float64 name="l_ce_ta" valueReference="32" description="CE length of the tibialis anterior" causality="output" variability="continuous" initial="calculated" declaredType="m shown in mm"/>
    <Float64 name="l_ce_sol" valueReference="33" description="CE length of the soleus" causality="output" variability="continuous" initial="calculated" declaredType="m shown in mm"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="27" dependencies="23"/>
    <Output valueReference="28" dependencies="23"/>
    <Output valueReference="29" dependencies="23"/>
    <Output valueReference="30" dependencies=""/>
    <Output valueReference="31" dependencies=""/>
    <Output valueReference="32" dependencies=""/>
    <Output valueReference="33" dependencies=""/>
    <InitialUnknown valueReference="27"/>
    <InitialUnknown valueReference="28"/>
    <InitialUnknown valueReference="29"/>
    <InitialUnknown valueReference="30"/>
    <InitialUnknown valueReference="31"/>
    <InitialUnknown valueReference="32"/>
    <InitialUnknown valueReference="33"/>
  </ModelStructure>

</fmiModelDescription>
