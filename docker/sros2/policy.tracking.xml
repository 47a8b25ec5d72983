<?xml version="1.0" encoding="UTF-8"?>
<policy version="0.2.0">
  <enclaves>
    <enclave path="/fost/reference">
      <profiles>
        <profile ns="/" node="reference">
          <topics publish="ALLOW">
            <topic>parameter_events</topic>
            <topic>reference</topic>
            <topic>reference/counters</topic>
            <topic>rosout</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>clock</topic>
            <topic>joint_states</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/fost/fost_controller">
      <profiles>
        <profile ns="/" node="fost_controller">
          <topics publish="ALLOW">
            <topic>fost_controller/commands</topic>
            <topic>fost_controller/counters</topic>
            <topic>fost_controller/state</topic>
            <topic>parameter_events</topic>
            <topic>rosout</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>clock</topic>
            <topic>joint_states</topic>
            <topic>parameter_events</topic>
            <topic>reference</topic>
          </topics>
          <services reply="ALLOW">
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
            <service>~reset</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/fost/plant">
      <profiles>
        <profile ns="/" node="plant">
          <topics publish="ALLOW">
            <topic>clock</topic>
            <topic>joint_states</topic>
            <topic>parameter_events</topic>
            <topic>plant/counters</topic>
            <topic>plant/status</topic>
            <topic>rosout</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>fost_controller/commands</topic>
            <topic>parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/fost/recorder">
      <profiles>
        <profile ns="/" node="recorder">
          <topics publish="ALLOW">
            <topic>parameter_events</topic>
            <topic>recorder/counters</topic>
            <topic>recorder/progress</topic>
            <topic>rosout</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>clock</topic>
            <topic>fost_controller/commands</topic>
            <topic>fost_controller/counters</topic>
            <topic>fost_controller/state</topic>
            <topic>joint_states</topic>
            <topic>parameter_events</topic>
            <topic>plant/counters</topic>
            <topic>plant/status</topic>
            <topic>reference</topic>
            <topic>reference/counters</topic>
          </topics>
          <services reply="ALLOW">
            <service>~describe_parameters</service>
            <service>~get_parameter_types</service>
            <service>~get_parameters</service>
            <service>~list_parameters</service>
            <service>~set_parameters</service>
            <service>~set_parameters_atomically</service>
            <service>~get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
